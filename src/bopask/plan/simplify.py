"""Post-processing of a raw tree path: greedy shortcuts, then RDP at 3 cm, every kept segment re-checked."""

from __future__ import annotations

import numpy as np

from bopask.plan.collision import CollisionWorld
from bopask.plan.rdp import point_segment_distance, rdp_mask


def shortcut(path: np.ndarray, world: CollisionWorld) -> np.ndarray:
    """Greedy visibility shortcut of a free path (N, 3): from each kept waypoint jump to the farthest
    later one joined by a free segment (all candidates tested in one batch). Returns (K, 3), K <= N."""
    out = [0]
    i, n = 0, len(path)
    while i < n - 1:
        j = np.arange(i + 1, n)
        free = world.segments_free(np.repeat(path[i:i + 1], len(j), 0), path[j])
        free[0] = True  # consecutive waypoints of a free path are joined by a free segment
        i = int(j[np.flatnonzero(free)[-1]])
        out.append(i)
    return path[out]


def rdp_checked(path: np.ndarray, world: CollisionWorld, tol_m: float) -> np.ndarray:
    """RDP of a free path (N, 3) at tol_m [m]; a simplified segment that is not free gets back the
    farthest point it dropped, until every segment is free (the original's segments are)."""
    keep = rdp_mask(path, tol_m)
    while True:
        idx = np.flatnonzero(keep)
        free = world.segments_free(path[idx[:-1]], path[idx[1:]])
        if free.all():
            return path[idx]
        for s in np.flatnonzero(~free):
            i, j = idx[s], idx[s + 1]
            d = point_segment_distance(path[i + 1:j], path[i], path[j])
            keep[i + 1 + int(np.argmax(d))] = True


def simplify_path(path: np.ndarray, world: CollisionWorld, tol_m: float) -> np.ndarray:
    """Shortcut, then checked RDP, of a free path (N, 3) [m]; returns (K, 3) with the same ends."""
    return rdp_checked(shortcut(path, world), world, tol_m)
