"""Ramer-Douglas-Peucker in 3D against known polylines and its own tolerance guarantee."""

from __future__ import annotations

import numpy as np

from bopask.plan.rdp import point_segment_distance, rdp


def _distance_to_polyline(p: np.ndarray, poly: np.ndarray) -> np.ndarray:
    return np.min([point_segment_distance(p, a, b) for a, b in zip(poly[:-1], poly[1:], strict=True)], axis=0)


def test_noisy_line_collapses_to_its_ends():
    rng = np.random.default_rng(0)
    t = np.linspace(0, 1, 50)[:, None]
    pts = t * [0.5, 0.2, 0.3] + rng.uniform(-0.01, 0.01, (50, 3))
    pts[[0, -1]] = [[0, 0, 0], [0.5, 0.2, 0.3]]
    out = rdp(pts, 0.03)
    assert np.array_equal(out, pts[[0, -1]])


def test_corners_kept_and_dropped_points_within_tolerance():
    corners = np.array([[0, 0, 0], [0, 0, 0.3], [0.4, 0, 0.3], [0.4, 0.2, 0.0]], float)
    pts = np.concatenate([np.linspace(a, b, 20, endpoint=False) for a, b in zip(corners[:-1], corners[1:],
                                                                               strict=True)] + [corners[-1:]])
    out = rdp(pts, 0.03)
    assert np.allclose(out, corners)
    rng = np.random.default_rng(1)
    wiggly = np.cumsum(rng.normal(0, 0.02, (300, 3)), axis=0)
    for tol in (0.01, 0.03, 0.1):
        simp = rdp(wiggly, tol)
        assert np.array_equal(simp[[0, -1]], wiggly[[0, -1]])
        assert _distance_to_polyline(wiggly, simp).max() <= tol + 1e-12
        assert len(simp) < len(wiggly)
