"""The occluded space behind an object seen only by depth: where its unseen back may be.

A depth camera sees an object's front; the rest of it lies behind those points along the camera rays.
Samples along each ray beyond an observed point, until the table or until they have gone `max_len_m`
horizontally, stand for that space as obstacle points. World frame z-up, table at z = 0, metres.
"""

from __future__ import annotations

import numpy as np


def shadow_points(points_world: np.ndarray, cam_world: np.ndarray, max_len_m: float, step_m: float) -> np.ndarray:
    """Samples (S, 3) [m] on the rays from cam_world (3,) through points_world (N, 3), beyond each point,
    every step_m [m], while above the table and within max_len_m [m] horizontally of their point; one
    sample kept per step_m cell (neighbouring rays overlap, and the region is a bound, not a measurement)."""
    d = points_world - cam_world
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    horiz = np.maximum(np.linalg.norm(d[:, :2], axis=1), 1e-9)
    t_max = max_len_m / horiz  # ray length that travels max_len_m horizontally
    with np.errstate(divide="ignore"):
        t_table = np.where(d[:, 2] < 0, -points_world[:, 2] / d[:, 2], np.inf)  # where the ray meets z = 0
    t_end = np.minimum(t_max, t_table)
    n = np.maximum(np.floor(t_end / step_m).astype(np.int64), 0)
    ray = np.repeat(np.arange(len(points_world)), n)
    first = np.cumsum(n) - n
    t = (np.arange(n.sum()) - first[ray] + 1) * step_m
    samples = points_world[ray] + t[:, None] * d[ray]
    cell = np.floor(samples / step_m).astype(np.int64) + (1 << 20)  # non-negative within ±2^20 cells
    key = (cell[:, 0] << 42) | (cell[:, 1] << 21) | cell[:, 2]
    _, keep = np.unique(key, return_index=True)
    return samples[np.sort(keep)]
