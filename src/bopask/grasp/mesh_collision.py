"""Gripper boxes against a triangle mesh, conservatively: no box that meets the mesh's solid is missed.

A box meets a closed solid iff some surface lies inside it or the box lies wholly inside the solid.
Surface: an adaptive bisection of the box (always along its longest half-extent) with the mesh's
unsigned distance at each cell centre (Open3D's BVH): a cell whose centre is farther from the
surface than its half-diagonal is clear; one whose centre is nearer than its smallest half-extent
holds surface (a hit, exact); cells are split until their half-diagonal is below `tol_m`, where a
remaining one counts as a hit (so a box within tol_m of the surface may be reported, never one that
truly meets it). Interior: a box with no surface in it is inside iff its centre is (ray-parity
occupancy, voted over 3 rays).
"""

from __future__ import annotations

import numpy as np

SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)  # (8, 3)


class MeshCollider:
    """One mesh in its own (model) frame, ready for box queries. vertices (V, 3) [m], faces (F, 3)."""

    def __init__(self, vertices_m: np.ndarray, faces: np.ndarray) -> None:
        import open3d as o3d

        self._o3c = o3d.core
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(o3d.core.Tensor(np.asarray(vertices_m, np.float32)),
                                 o3d.core.Tensor(np.asarray(faces, np.uint32)))
        self.lo, self.hi = np.asarray(vertices_m).min(0), np.asarray(vertices_m).max(0)

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Unsigned distances (N,) [m] of points (N, 3) in the model frame to the surface."""
        return self.scene.compute_distance(self._o3c.Tensor(points.astype(np.float32))).numpy().astype(float)

    def inside(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: points (N, 3) in the model frame inside the solid."""
        occ = self.scene.compute_occupancy(self._o3c.Tensor(points.astype(np.float32)), nsamples=3)
        return occ.numpy() > 0.5

    def boxes_hit(self, R_model_from_box: np.ndarray, centres_model: np.ndarray, half_m: np.ndarray,
                  tol_m: float = 0.001) -> np.ndarray:
        """(K,) bool: which of K oriented boxes meet the solid.

        R_model_from_box: (K, 3, 3) box axes in the model frame; centres_model: (K, 3) [m];
        half_m: (K, 3) half-extents [m] along the box axes.
        """
        K = len(centres_model)
        hit = np.zeros(K, bool)
        if K == 0:
            return hit
        # Cheap separation first: the box's corners against the mesh's AABB, and the AABB's corners along
        # the box's axes (6 of the 15 separating axes of two boxes).
        corners = centres_model[:, None] + np.einsum("kij,ksj->ksi", R_model_from_box, SIGNS[None] * half_m[:, None])
        sep = np.any(corners.min(1) > self.hi, 1) | np.any(corners.max(1) < self.lo, 1)
        c_aabb, h_aabb = (self.lo + self.hi) / 2, (self.hi - self.lo) / 2
        aabb_corners = c_aabb + SIGNS * h_aabb  # (8, 3)
        local = np.einsum("kji,kcj->kci", R_model_from_box, aabb_corners[None] - centres_model[:, None])
        sep |= np.any(local.min(1) > half_m, 1) | np.any(local.max(1) < -half_m, 1)
        todo = np.flatnonzero(~sep)
        if len(todo) == 0:
            return hit
        owner, c, h = todo, centres_model[todo], half_m[todo]
        surface = np.zeros(K, bool)
        while len(owner):
            d = self.distance(c)
            r = np.linalg.norm(h, axis=1)
            found = (d <= h.min(1)) | (r <= tol_m) & (d <= r)
            surface[owner[found]] = True
            split = (d <= r) & ~found & ~surface[owner]
            owner, c, h = owner[split], c[split], h[split]
            ax = np.argmax(h, axis=1)
            rows = np.arange(len(owner))
            h = h.copy()
            h[rows, ax] /= 2
            step = R_model_from_box[owner, :, ax] * h[rows, ax, None]  # (n, 3): the split axis, a quarter-box
            owner, c, h = np.concatenate([owner, owner]), np.concatenate([c - step, c + step]), np.concatenate([h, h])
        hit |= surface
        rest = todo[~surface[todo]]
        if len(rest):
            hit[rest] = self.inside(centres_model[rest])
        return hit
