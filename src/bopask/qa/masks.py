"""Mask helpers for rearrangement targets: a marker point inside a mask and COCO RLE for JSON."""

from __future__ import annotations

import numpy as np


def interior_point(mask: np.ndarray) -> list[float]:
    """[u, v] [px] of the mask (H, W) bool pixel farthest from its border (first in row-major order on ties)."""
    from scipy.ndimage import distance_transform_edt

    rows, cols = np.flatnonzero(mask.any(1)), np.flatnonzero(mask.any(0))
    if len(rows) == 0:
        return [0.0, 0.0]
    # Exact on the mask's box padded by one background ring: any farther background lies beyond that ring.
    r0, c0 = rows[0], cols[0]
    crop = mask[r0:rows[-1] + 1, c0:cols[-1] + 1]
    d = distance_transform_edt(np.pad(crop, 1))[1:-1, 1:-1]
    v, u = np.unravel_index(int(np.argmax(d)), d.shape)
    return [float(u + c0), float(v + r0)]


def mask_rle(mask: np.ndarray) -> dict:
    """COCO RLE of a mask (H, W) bool as pycocotools encodes it, counts as str: {"size": [H, W], "counts"}."""
    from pycocotools import mask as cocomask

    rle = cocomask.encode(np.asfortranarray(mask.astype(np.uint8)))
    return {"size": [int(s) for s in rle["size"]], "counts": rle["counts"].decode("ascii")}
