"""Ramer-Douglas-Peucker simplification of a 3D polyline, with distances vectorised per range."""

from __future__ import annotations

import numpy as np


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance (N,) [m] of points p (N, 3) to the segment a→b, a, b (3,) or (N, 3)."""
    ab = b - a
    denom = np.maximum(np.sum(ab * ab, axis=-1), 1e-24)
    t = np.clip(np.sum((p - a) * ab, axis=-1) / denom, 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


def rdp_mask(points: np.ndarray, tol_m: float) -> np.ndarray:
    """(N,) bool: the points (N, 3) that RDP keeps at tolerance tol_m [m]; the ends always."""
    n = len(points)
    keep = np.zeros(n, bool)
    if n == 0:
        return keep
    keep[[0, n - 1]] = True
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        d = point_segment_distance(points[i + 1:j], points[i], points[j])
        k = int(np.argmax(d))
        if d[k] > tol_m:
            m = i + 1 + k
            keep[m] = True
            stack += [(i, m), (m, j)]
    return keep


def rdp(points: np.ndarray, tol_m: float) -> np.ndarray:
    """The RDP-simplified polyline (K, 3) of points (N, 3) at tolerance tol_m [m]."""
    points = np.asarray(points, float)
    return points[rdp_mask(points, tol_m)]
