"""Relative depth of object pairs: which is farther from the camera, with a margin."""

from __future__ import annotations

import numpy as np

from bopask.relations.spatial import RelationConfig, tristate


def camera_distances(centers_world: np.ndarray, T_world_from_cam: np.ndarray) -> np.ndarray:
    """Euclidean distances (N,) [m] from the camera centre to points centers_world (N, 3) [m]."""
    return np.linalg.norm(np.asarray(centers_world, float) - T_world_from_cam[:3, 3], axis=1)


def depth_matrix(centers_world: np.ndarray, T_world_from_cam: np.ndarray, cfg: RelationConfig) -> dict[str, np.ndarray]:
    """Tri-state (N, N) int8 matrices: M["farther"][i, j] = 1 when object i is farther than j by the margin."""
    d = camera_distances(centers_world, T_world_from_cam)
    dd = d[:, None] - d[None, :]
    far = tristate(dd > cfg.depth_margin_m, dd < -cfg.depth_margin_m)
    return {"farther": far, "closer": far.T.copy()}
