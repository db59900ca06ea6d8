"""scene_gt_info entries as bop_toolkit's calc_gt_info computes them, from renders of a frame."""

from __future__ import annotations

import numpy as np

from bopask.render import InstanceRender, box_2d


def gt_info_entry(full: InstanceRender, mask_visib: np.ndarray, depth_m: np.ndarray) -> dict:
    """One scene_gt_info entry.

    full: the instance rendered alone (silhouette and bbox_obj may leave the image); mask_visib (H, W) bool:
    its visible pixels; depth_m (H, W) [m]: the frame's depth as written (0 = invalid).
    """
    mask = full.depth_m > 0
    v, u = np.nonzero(mask_visib)
    px_visib = int(mask_visib.sum())
    return {
        "bbox_obj": [int(x) for x in full.bbox_obj],
        "bbox_visib": [int(x) for x in box_2d(np.stack([u, v], 1))],
        "px_count_all": int(full.px_count_all),
        "px_count_valid": int(np.sum(depth_m[mask] > 0)),
        "px_count_visib": px_visib,
        "visib_fract": float(px_visib / full.px_count_all) if full.px_count_all > 0 else 0.0,
    }
