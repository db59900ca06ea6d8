"""Clearance of a path from the objects themselves (meshes, or observed points), not from our boxes.

Only path points inside an object's box grown by the clearance can come closer than the clearance to it,
so only those are measured: exactly against the mesh (Open3D, one scene per object, built on first use),
or against the observed points for objects without a mesh.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from bopask.plan.collision import sample_segments
from bopask.scene import Layout


def densify(path: np.ndarray, step_m: float) -> np.ndarray:
    """Points (P, 3) along the polyline path (N, 3) [m], at most step_m [m] apart, vertices included."""
    if len(path) < 2:
        return np.asarray(path, float)
    return sample_segments(path[:-1], path[1:], step_m)[0]


class ObjectClearance:
    """Distances to the objects of one layout, with each object's distance structure cached."""

    def __init__(self, layout: Layout) -> None:
        self.layout = layout
        boxes = [o.aabb_world() for o in layout.objects]
        self.lo = np.array([b[0] for b in boxes]).reshape(-1, 3)
        self.hi = np.array([b[1] for b in boxes]).reshape(-1, 3)
        self._dist: dict[int, object] = {}

    def _distance_fn(self, i: int):
        if i not in self._dist:
            o = self.layout.objects[i]
            if o.model is not None:
                import open3d as o3d

                scene = o3d.t.geometry.RaycastingScene()
                scene.add_triangles(o3d.core.Tensor(o.vertices_world().astype(np.float32)),
                                    o3d.core.Tensor(o.model.faces.astype(np.uint32)))
                self._dist[i] = lambda p, s=scene: s.compute_distance(o3d.core.Tensor(p.astype(np.float32))).numpy()
            else:
                tree = cKDTree(o.points_world)
                self._dist[i] = lambda p, t=tree: t.query(p)[0]
        return self._dist[i]

    def min_distance(self, points: np.ndarray, within_m: float) -> float:
        """Smallest distance [m] from points (P, 3) [m] to any object, exact below within_m (else >= within_m)."""
        best = np.inf
        for i in range(len(self.lo)):
            near = np.all((points >= self.lo[i] - within_m) & (points <= self.hi[i] + within_m), axis=1)
            if near.any():
                best = min(best, float(self._distance_fn(i)(points[near]).min()))
        return best if best < within_m else max(best, within_m)

    def path_clear(self, path: np.ndarray, clearance_m: float, step_m: float = 0.002) -> bool:
        """True when the path (N, 3) [m], sampled every step_m, keeps clearance_m (to 1 mm) from every object."""
        return self.min_distance(densify(path, step_m), clearance_m) >= clearance_m - 1e-3
