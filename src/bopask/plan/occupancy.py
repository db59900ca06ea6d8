"""A dense voxel grid of a point cloud, inflated by a radius, for O(1) collision queries.

Guarantee: a point lying in a free voxel is farther than `radius_m` from every cloud point. A voxel is
blocked when its centre lies within reach = radius_m + h of a cloud point (h = half the voxel diagonal).
Each voxel's state is decided exactly by a k-d tree the first time a query touches it and stored in the
dense grid (the planner touches a small part of the volume, so no time goes into the rest); every later
query of that voxel is one array lookup. Outside the grid, queries go to the tree directly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

_UNKNOWN, _FREE, _BLOCKED = 0, 1, 2


@dataclass(frozen=True)
class OccupancyGrid:
    """A voxel grid over a cloud, each voxel decided on its first query: blocked when its centre lies within
    `reach_m` of a cloud point (the cloud inflated by radius_m [m], conservatively)."""

    origin: np.ndarray  # (3,) [m] min corner of voxel (0, 0, 0)
    voxel_m: float
    state: np.ndarray  # (nx, ny, nz) int8: 0 not yet decided, 1 free, 2 blocked (filled on first query)
    tree: cKDTree  # over the cloud points
    radius_m: float

    @staticmethod
    def build(points: np.ndarray, lo: np.ndarray, hi: np.ndarray, voxel_m: float, radius_m: float) -> OccupancyGrid:
        """Grid over the box [lo, hi] (3,) [m] of the cloud points (N, 3) [m] inflated by radius_m [m]."""
        points = np.asarray(points, float).reshape(-1, 3)
        shape = np.maximum(np.ceil((np.asarray(hi) - lo) / voxel_m).astype(int), 1)
        return OccupancyGrid(np.asarray(lo, float), float(voxel_m), np.zeros(shape, np.int8), cKDTree(points),
                             float(radius_m))

    @property
    def reach_m(self) -> float:
        """[m] a voxel is blocked when its centre lies within this distance of a cloud point."""
        return self.radius_m + self.voxel_m * np.sqrt(3) / 2

    def blocked(self) -> np.ndarray:
        """(nx, ny, nz) bool of the whole grid, deciding every voxel (for inspection and tests)."""
        self._decide(np.flatnonzero(self.state.ravel() == _UNKNOWN))
        return self.state == _BLOCKED

    def _decide(self, flat: np.ndarray) -> None:
        """Decide the voxels at flat indices (K,) exactly."""
        if len(flat) == 0:
            return
        ijk = np.column_stack(np.unravel_index(flat, self.state.shape))
        if self.tree.n:
            d, _ = self.tree.query(self.origin + (ijk + 0.5) * self.voxel_m, distance_upper_bound=self.reach_m)
            hit = np.isfinite(d)
        else:
            hit = np.zeros(len(flat), bool)
        self.state.ravel()[flat] = np.where(hit, _BLOCKED, _FREE)

    def points_free(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: points (N, 3) [m] farther than radius_m from every cloud point (conservative in-grid)."""
        ijk = np.floor((points - self.origin) / self.voxel_m).astype(np.int64)
        inside = np.all((ijk >= 0) & (ijk < self.state.shape), axis=1)
        free = np.ones(len(points), bool)
        flat = np.ravel_multi_index(ijk[inside].T, self.state.shape)
        st = self.state.ravel()[flat]
        if (st == _UNKNOWN).any():
            self._decide(np.unique(flat[st == _UNKNOWN]))
            st = self.state.ravel()[flat]
        free[inside] = st == _FREE
        if (~inside).any() and self.tree.n:
            d, _ = self.tree.query(points[~inside], distance_upper_bound=self.radius_m)
            free[~inside] = ~np.isfinite(d)
        return free
