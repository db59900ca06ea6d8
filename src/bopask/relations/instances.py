"""Telling apart several instances of one object in a view: leftmost, rightmost, nearest, farthest."""

from __future__ import annotations

import numpy as np

from bopask.relations.depth import camera_distances
from bopask.relations.spatial import RelationConfig, table_axes

QUALIFIERS = ("leftmost", "rightmost", "nearest", "farthest")


def instance_qualifiers(obj_ids: np.ndarray, centers_world: np.ndarray, T_world_from_cam: np.ndarray,
                        cfg: RelationConfig) -> list[list[str] | None]:
    """For each object (N,), the qualifiers that single it out among the instances of its obj_id.

    [] when its obj_id appears once (no qualifier needed); None when no qualifier separates it from its
    twins by the margin (it cannot be named unambiguously, so it is not asked about).
    centers_world: (N, 3) [m].
    """
    ids = np.asarray(obj_ids)
    c = np.asarray(centers_world, float)
    right, _ = table_axes(T_world_from_cam)
    keys = {"leftmost": c @ right, "rightmost": -(c @ right)}
    dist = camera_distances(c, T_world_from_cam)
    keys |= {"nearest": dist, "farthest": -dist}
    margins = {"leftmost": cfg.lateral_margin_m, "rightmost": cfg.lateral_margin_m,
               "nearest": cfg.depth_margin_m, "farthest": cfg.depth_margin_m}
    out: list[list[str] | None] = []
    for i in range(len(ids)):
        twins = np.flatnonzero((ids == ids[i]) & (np.arange(len(ids)) != i))
        if len(twins) == 0:
            out.append([])
            continue
        q = [name for name in QUALIFIERS if keys[name][i] < keys[name][twins].min() - margins[name]]
        out.append(q or None)
    return out
