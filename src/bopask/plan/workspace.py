"""The sampling volume of a layout: 20 cm beyond the convex hull of the object centres, lifted above them.

BOP-Ask: "adaptively computed bounds that extend 20 cm beyond the convex hull of object positions, with
vertical search space biased toward regions above the workspace". World frame z-up, table at z = 0, metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from bopask.scene import Layout


def convex_hull_xy(points_xy: np.ndarray) -> np.ndarray:
    """Counter-clockwise hull vertices (H, 2) of points (N, 2); fewer than 3 when they are collinear."""
    pts = np.unique(np.round(np.asarray(points_xy, float), 9), axis=0)
    if len(pts) >= 3:
        try:
            return pts[ConvexHull(pts).vertices]
        except QhullError:  # collinear: the hull is the segment between the extremes
            pass
    if len(pts) <= 1:
        return pts
    d = pts - pts[0]
    axis = d[np.argmax(np.linalg.norm(d, axis=1))]
    t = d @ axis
    return pts[[np.argmin(t), np.argmax(t)]]


def distance_to_polygon(xy: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance (N,) [m] of points xy (N, 2) to a convex CCW polygon poly (H, 2) (0 inside); H may be 1 or 2."""
    a = poly
    b = np.concatenate([poly[1:], poly[:1]])
    ab = b - a  # (H, 2); a zero edge for H = 1
    ap = xy[:, None, :] - a[None]  # (N, H, 2)
    t = np.clip((ap * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-18), 0.0, 1.0)
    d = np.linalg.norm(ap - t[..., None] * ab, axis=-1).min(axis=1)
    if len(poly) >= 3:
        cross = ab[None, :, 0] * ap[..., 1] - ab[None, :, 1] * ap[..., 0]
        d[np.all(cross >= 0, axis=1)] = 0.0
    return d


@dataclass(frozen=True)
class Workspace:
    """Where the planner samples: xy within `margin_m` of the hull, z in [0, hi[2]], biased above `z_above_m`."""

    hull_xy: np.ndarray  # (H, 2) [m] CCW hull of the object centres
    margin_m: float
    lo: np.ndarray  # (3,) [m] box around the sampling volume; lo[2] = 0 (table)
    hi: np.ndarray  # (3,) [m]
    z_above_m: float  # [m] the top of the tallest object: samples above it make paths lift

    @staticmethod
    def from_layout(layout: Layout, margin_m: float = 0.2, top_extra_m: float | None = None) -> Workspace:
        """Bounds from the layout's objects; the ceiling is the tallest top + `top_extra_m` (default: margin)."""
        centres = np.array([o.center_world() for o in layout.objects])
        tops = np.array([o.aabb_world()[1][2] for o in layout.objects])
        hull = convex_hull_xy(centres[:, :2])
        z_top = float(tops.max())
        up = margin_m if top_extra_m is None else top_extra_m
        lo = np.array([*(hull.min(0) - margin_m), 0.0])
        hi = np.array([*(hull.max(0) + margin_m), z_top + up])
        return Workspace(hull, margin_m, lo, hi, z_top)

    def sample(self, rng: np.random.Generator, n: int, above_frac: float) -> np.ndarray:
        """n points (n, 3) [m]: xy uniform in the buffered hull; z uniform above the objects with
        probability `above_frac`, else uniform over the whole height."""
        out = np.empty((0, 2))
        while len(out) < n:  # rejection from the box; the buffered hull fills at least pi/4 of it
            xy = rng.uniform(self.lo[:2], self.hi[:2], size=(2 * n, 2))
            out = np.concatenate([out, xy[distance_to_polygon(xy, self.hull_xy) <= self.margin_m]])
        above = rng.random(n) < above_frac
        z_lo = np.where(above, min(self.z_above_m, self.hi[2]), self.lo[2])
        z = z_lo + rng.random(n) * (self.hi[2] - z_lo)
        return np.column_stack([out[:n], z])
