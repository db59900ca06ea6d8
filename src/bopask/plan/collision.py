"""The collision world of a layout: inflated object boxes, an occupancy grid of the measured cloud, the table.

World frame z-up, table at z = 0, metres. The path is that of a carried object's bottom centre: the object,
an axis-aligned box of half-extents (hx, hy) and height h above that point (its orientation kept while
carried), is kept clear of every other object's box by growing each box by the clearance and by the carried
box (the Minkowski sum: (hx, hy) on each side, h downwards); a point object (no carried box) is the default.
A point is free when it lies outside every object's axis-aligned box grown so, above the table by the clearance (plus a band, see below), and farther than the
clearance from every cloud point (the scene cloud, the points of objects without a mesh, and the space
those objects hide from the camera). Segments are tested exactly against the boxes (slab test) and by samples
at most `step_m` apart against the grid, whose radius is grown by step_m / 2 so that every point of a free
segment keeps the clearance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bopask.plan.occupancy import OccupancyGrid
from bopask.plan.shadow import shadow_points
from bopask.plan.workspace import Workspace
from bopask.scene import Layout


def segments_hit_boxes(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(M,) bool: segment a→b (M, 3) meets any closed box [lo, hi] (B, 3) (slab test, vectorised)."""
    if len(lo) == 0:
        return np.zeros(len(a), bool)
    d = (b - a)[:, None, :]  # (M, 1, 3)
    a = a[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo[None] - a) / d
        t2 = (hi[None] - a) / d
    parallel = d == 0
    inside = (a >= lo[None]) & (a <= hi[None])
    tmin = np.where(parallel, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2)).max(-1)
    tmax = np.where(parallel, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2)).min(-1)
    return np.any((tmax >= np.maximum(tmin, 0.0)) & (tmin <= 1.0), axis=1)


def sample_segments(a: np.ndarray, b: np.ndarray, step_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Points (P, 3) along segments a→b (M, 3), ends included, at most step_m apart; and their segment (P,)."""
    n = np.ceil(np.linalg.norm(b - a, axis=1) / step_m).astype(np.int64) + 1
    seg = np.repeat(np.arange(len(a)), n)
    first = np.cumsum(n) - n
    t = (np.arange(n.sum()) - first[seg]) / np.maximum(n - 1, 1)[seg]
    return a[seg] + t[:, None] * (b - a)[seg], seg


@dataclass(frozen=True)
class CollisionWorld:
    """Obstacles of a layout in the world frame: grown object boxes, the table plane and the inflated cloud."""

    boxes_lo: np.ndarray  # (B, 3) [m] object boxes grown by the clearance (and the carried box)
    boxes_hi: np.ndarray  # (B, 3) [m]
    box_owner: np.ndarray  # (B,) index of each box's object in layout.objects
    z_min_m: float  # [m] lowest free height
    grid: OccupancyGrid | None  # measured cloud, inflated
    clearance_m: float
    step_m: float  # [m] sample spacing along segments for the grid

    @staticmethod
    def from_layout(layout: Layout, ignore: tuple[int, ...] = (), clearance_m: float = 0.02,
                    bounds: tuple[np.ndarray, np.ndarray] | None = None, voxel_m: float = 0.005,
                    table_band_m: float = 0.01, boxes_to_table: bool = True,
                    shadow_max_m: float = 0.15, carried_m: np.ndarray | None = None) -> CollisionWorld:
        """Obstacles of every object not in `ignore` (indices into layout.objects) and of the scene cloud.

        bounds: (lo, hi) (3,) [m] of the dense grid (default: the layout's sampling volume).
        voxel_m: grid cell size [m]. table_band_m: cloud points below this height are the table itself,
        replaced by the plane z = 0 (free space starts at clearance + band). boxes_to_table: boxes of
        objects without a mesh (depth clouds see only their front) reach down to the table. shadow_max_m: the
        space behind such an object as seen from the first view's camera, up to the object's horizontal
        extent or shadow_max_m [m] (0: none), is an obstacle too (its unseen back is there). carried_m:
        (hx, hy, h) (3,) [m] of the carried object's box about the path point (see the module doc), or None.
        """
        grow_lo = np.full(3, clearance_m)
        grow_hi = np.full(3, clearance_m)
        if carried_m is not None:
            hx, hy, h = np.asarray(carried_m, float)
            grow_lo, grow_hi = grow_lo + [hx, hy, h], grow_hi + [hx, hy, 0.0]
        keep = [i for i in range(len(layout.objects)) if i not in set(ignore)]
        lo, hi, clouds = [], [], []
        for i in keep:
            o = layout.objects[i]
            b_lo, b_hi = o.aabb_world()
            if o.model is None:
                clouds.append(o.points_world)
                if shadow_max_m > 0 and layout.views:
                    extent = min(float(np.ptp(o.points_world[:, :2], axis=0).max()), shadow_max_m)
                    clouds.append(shadow_points(o.points_world, layout.views[0].T_world_from_cam[:3, 3], extent,
                                                voxel_m))
                if boxes_to_table:
                    b_lo = np.array([b_lo[0], b_lo[1], min(b_lo[2], 0.0)])
            lo.append(b_lo - grow_lo)
            hi.append(b_hi + grow_hi)
        if layout.scene_points_world is not None and len(layout.scene_points_world):
            pts = np.asarray(layout.scene_points_world, float)
            for i in ignore:  # the cloud of an ignored object is whatever lies in its box
                o_lo, o_hi = layout.objects[i].aabb_world()
                pts = pts[~np.all((pts >= o_lo - clearance_m) & (pts <= o_hi + clearance_m), axis=1)]
            clouds.append(pts)
        cloud = np.concatenate(clouds) if clouds else np.zeros((0, 3))
        cloud = cloud[np.all(np.isfinite(cloud), axis=1) & (cloud[:, 2] >= table_band_m)]
        grid = None
        if len(cloud):
            if bounds is None:
                ws = Workspace.from_layout(layout)
                bounds = (ws.lo, ws.hi)
            grid = OccupancyGrid.build(cloud, np.asarray(bounds[0], float), np.asarray(bounds[1], float),
                                       voxel_m, clearance_m + voxel_m / 2)
        z_min = clearance_m + (table_band_m if grid is not None else 0.0)
        return CollisionWorld(np.array(lo).reshape(-1, 3), np.array(hi).reshape(-1, 3), np.array(keep, int),
                              z_min, grid, clearance_m, voxel_m)

    def points_free(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool for points (N, 3) [m]."""
        points = np.asarray(points, float).reshape(-1, 3)
        free = points[:, 2] >= self.z_min_m
        if len(self.boxes_lo):
            in_box = np.all((points[:, None] >= self.boxes_lo[None]) & (points[:, None] <= self.boxes_hi[None]), -1)
            free &= ~in_box.any(1)
        if self.grid is not None:
            free[free] = self.grid.points_free(points[free])
        return free

    def segments_free(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(M,) bool: every point of segment a→b (M, 3) [m] is free."""
        a = np.asarray(a, float).reshape(-1, 3)
        b = np.asarray(b, float).reshape(-1, 3)
        free = (a[:, 2] >= self.z_min_m) & (b[:, 2] >= self.z_min_m)  # z is linear along a segment
        free[free] = ~segments_hit_boxes(a[free], b[free], self.boxes_lo, self.boxes_hi)
        if self.grid is not None and free.any():
            idx = np.flatnonzero(free)
            pts, seg = sample_segments(a[idx], b[idx], self.step_m)
            hit = np.bincount(seg, weights=~self.grid.points_free(pts), minlength=len(idx)) > 0
            free[idx[hit]] = False
        return free
