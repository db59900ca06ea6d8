"""Unknown objects from depth alone: connected patches of continuous depth on a subsampled image grid.

Used when a capture has no mask.png: what stands on a plane without being part of it (a cup, a box, a
table leg) is a patch of pixels above it, cut from its neighbours where depth jumps, so that a support
can be told by the objects resting on it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from bopask.geometry import depth_to_points_image
from bopask.perception.cloud import flying_pixels, valid_depth


@dataclass(frozen=True)
class DepthGrid:
    """An organised cloud subsampled by `stride`: sample (i, j) is full-image pixel (u, v) = (j·s, i·s)."""

    points_cam: np.ndarray  # (h, w, 3) [m], NaN where invalid
    usable: np.ndarray  # (h, w) bool: valid depth, not at a depth jump
    stride: int


def depth_grid(depth_m: np.ndarray, K: np.ndarray, max_side_px: int = 320, rel_jump: float = 0.05,
               min_jump_m: float = 0.02) -> DepthGrid:
    """Subsample depth (H, W) [m] (intrinsics K (3, 3)) to at most max_side_px a side; samples next to a
    depth jump of more than max(min_jump_m, rel_jump · depth) are not usable (they cut segments apart)."""
    stride = max(1, int(np.ceil(max(depth_m.shape) / max_side_px)))
    d = np.ascontiguousarray(depth_m[::stride, ::stride])
    Ks = K.astype(float).copy()
    Ks[:2] /= stride
    return DepthGrid(depth_to_points_image(d, Ks), valid_depth(d) & ~flying_pixels(d, rel_jump, min_jump_m), stride)


def segments(mask: np.ndarray, min_px: int = 12) -> tuple[np.ndarray, int]:
    """4-connected segments of mask (h, w) bool with at least min_px samples: ids (h, w) int32 (0 = none,
    1..k) and k."""
    lab, k = ndimage.label(mask)
    if k == 0:
        return lab.astype(np.int32), 0
    keep = np.bincount(lab.ravel(), minlength=k + 1) >= min_px
    keep[0] = False
    new = np.zeros(k + 1, np.int32)
    new[keep] = np.arange(1, int(keep.sum()) + 1)
    return new[lab], int(keep.sum())


def segment_percentiles(values: np.ndarray, ids: np.ndarray, k: int, q: float) -> np.ndarray:
    """The q-th percentile (k,) of values (N,) within each segment 1..k of ids (N,) (NaN for empty ones)."""
    out = np.full(k, np.nan)
    sel = ids > 0
    v, i = values[sel], ids[sel]
    order = np.lexsort((v, i))
    v, i = v[order], i[order]
    start = np.searchsorted(i, np.arange(1, k + 1), side="left")
    end = np.searchsorted(i, np.arange(1, k + 1), side="right")
    has = end > start
    pos = start + np.floor((q / 100.0) * (end - start - 1)).astype(np.int64)
    out[has] = v[pos[has]]
    return out
