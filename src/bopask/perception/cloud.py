"""Point clouds from depth: back-projection without flying pixels, normals, voxels, outliers, fusion.

All points are (N, 3) float64 [m] in the frame their name gives (`points_cam`, `points_world`).
Depth is (H, W) [m] with 0, NaN or inf as invalid (SPEC).
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import maximum_filter, minimum_filter
from scipy.spatial import cKDTree

from bopask.geometry import backproject, transform_points

# SmartShopper's perception parameters: 6 mm voxels, points beyond 0.3 m from the object's mean dropped.
VOXEL_M = 0.006
MAX_DIST_FROM_MEAN_M = 0.3


def valid_depth(depth_m: np.ndarray) -> np.ndarray:
    """Pixels (H, W) bool with a usable depth (finite and > 0)."""
    return np.isfinite(depth_m) & (depth_m > 0)


def flying_pixels(depth_m: np.ndarray, rel_jump: float = 0.03, min_jump_m: float = 0.01) -> np.ndarray:
    """Pixels (H, W) bool at depth discontinuities: some 8-neighbour's depth differs by more than
    max(min_jump_m, rel_jump · depth). Mixed foreground/background returns live there; real sensors
    smear them across the gap. Invalid neighbours are ignored.
    """
    ok = valid_depth(depth_m)
    d = np.where(ok, depth_m, 0).astype(np.float32)
    hi = maximum_filter(d, size=3, mode="nearest")
    lo = minimum_filter(np.where(ok, d, np.inf), size=3, mode="nearest")
    thr = np.maximum(min_jump_m, rel_jump * d)
    return ok & (((hi - d) > thr) | ((d - lo) > thr))


def depth_to_cloud(depth_m: np.ndarray, K: np.ndarray, mask: np.ndarray | None = None,
                   drop_flying: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Depth (H, W) [m] → points_cam (N, 3) [m] and their pixels uv_px (N, 2) int.

    Invalid pixels, pixels outside `mask` (H, W) bool and (by default) flying pixels are dropped.
    """
    keep = valid_depth(depth_m)
    if mask is not None:
        keep &= mask
    if drop_flying:
        keep &= ~flying_pixels(depth_m)
    return backproject(depth_m, K, keep)


def outlier_mask(points: np.ndarray, max_dist_from_mean_m: float = MAX_DIST_FROM_MEAN_M, nb_neighbors: int = 20,
                 std_ratio: float = 2.0) -> np.ndarray:
    """Keep-mask (N,) bool: drop points farther than max_dist_from_mean_m from the mean, then
    statistical outliers (mean distance to the nb_neighbors nearest beyond mean + std_ratio·std, and
    beyond 1.5× its median).
    """
    keep = np.zeros(len(points), bool)
    if len(points) == 0:
        return keep
    near = np.linalg.norm(points - points.mean(0), axis=1) <= max_dist_from_mean_m
    idx = np.flatnonzero(near)
    k = min(nb_neighbors, len(idx) - 1)
    if k < 2:
        keep[idx] = True
        return keep
    dist, _ = cKDTree(points[idx]).query(points[idx], k=k + 1)
    mean_d = dist[:, 1:].mean(1)
    # On a regular grid the spread is tiny and plain mean + k·std would strip the borders: floor it.
    thr = max(mean_d.mean() + std_ratio * mean_d.std(), 1.5 * float(np.median(mean_d)))
    keep[idx[mean_d <= thr]] = True
    return keep


def remove_outliers(points: np.ndarray, max_dist_from_mean_m: float = MAX_DIST_FROM_MEAN_M, nb_neighbors: int = 20,
                    std_ratio: float = 2.0) -> np.ndarray:
    """The points (M, 3) that `outlier_mask` keeps."""
    return points[outlier_mask(points, max_dist_from_mean_m, nb_neighbors, std_ratio)]


def _voxel_groups(points: np.ndarray, voxel_m: float) -> tuple[np.ndarray, int]:
    """Voxel index (N,) of each point, numbered in sorted voxel order, and the number of voxels."""
    cell = np.floor(points / voxel_m).astype(np.int64)
    cell -= cell.min(0)
    span = cell.max(0) + 1
    # One int64 key per voxel (lexicographic in x, y, z): a 1-D unique is far faster than unique(axis=0).
    key = (cell[:, 0] * span[1] + cell[:, 1]) * span[2] + cell[:, 2]
    _, inv = np.unique(key, return_inverse=True)
    inv = inv.ravel()
    return inv, int(inv.max()) + 1 if len(inv) else 0


def _voxel_sums(values: np.ndarray, inv: np.ndarray, n: int) -> np.ndarray:
    """Per-voxel sums (n, 3) of values (N, 3) grouped by voxel index inv (N,)."""
    return np.stack([np.bincount(inv, values[:, i], n) for i in range(3)], 1)


def voxel_down(points: np.ndarray, voxel_m: float = VOXEL_M) -> np.ndarray:
    """Centroids (M, 3) of the points (N, 3) in each occupied voxel of edge voxel_m [m], in sorted voxel order."""
    if len(points) == 0:
        return points.reshape(0, 3)
    inv, n = _voxel_groups(points, voxel_m)
    cnt = np.bincount(inv, minlength=n).astype(float)
    return _voxel_sums(points, inv, n) / cnt[:, None]


def voxel_down_normals(points: np.ndarray, normals: np.ndarray, voxel_m: float = VOXEL_M
                       ) -> tuple[np.ndarray, np.ndarray]:
    """`voxel_down` carrying unit normals (N, 3): per voxel the centroid (M, 3) and renormalised mean normal (M, 3)."""
    if len(points) == 0:
        return points.reshape(0, 3), normals.reshape(0, 3)
    inv, n = _voxel_groups(points, voxel_m)
    cnt = np.bincount(inv, minlength=n).astype(float)
    p = _voxel_sums(points, inv, n) / cnt[:, None]
    nm = _voxel_sums(normals, inv, n)
    nm /= np.maximum(np.linalg.norm(nm, axis=1, keepdims=True), 1e-12)
    return p, nm


def estimate_normals(points: np.ndarray, k: int | None = 20, radius: float | None = None,
                     towards: np.ndarray | None = None) -> np.ndarray:
    """Unit normals (N, 3) by PCA of each point's neighbourhood (Open3D): k nearest, or within radius [m],
    or both (at most k within radius). Each is flipped to face the point `towards` (3,) (default: the
    origin, i.e. the camera for points_cam).
    """
    import open3d as o3d

    if len(points) == 0:
        return points.reshape(0, 3)
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, np.float64)))
    if k is not None and radius is not None:
        param = o3d.geometry.KDTreeSearchParamHybrid(radius=radius, max_nn=k)
    elif radius is not None:
        param = o3d.geometry.KDTreeSearchParamRadius(radius=radius)
    else:
        param = o3d.geometry.KDTreeSearchParamKNN(knn=k or 20)
    pc.estimate_normals(param)
    n = np.asarray(pc.normals)
    eye = np.zeros(3) if towards is None else np.asarray(towards, float)
    flip = np.einsum("ij,ij->i", n, eye - points) < 0
    n[flip] *= -1
    return n


def object_cloud(depth_m: np.ndarray, K: np.ndarray, mask: np.ndarray, voxel_m: float | None = None,
                 filter_outliers: bool = True) -> np.ndarray:
    """points_cam (N, 3) [m] of one object's mask (H, W) bool: valid, non-flying depth pixels, optionally
    voxelised, with outliers (0.3 m from the mean, then statistical) removed.
    """
    pts, _ = depth_to_cloud(depth_m, K, mask)
    if voxel_m:
        pts = voxel_down(pts, voxel_m)
    if filter_outliers:
        pts = remove_outliers(pts)
    return pts


def fuse_views(views: list[tuple[np.ndarray, np.ndarray]], voxel_m: float | None = VOXEL_M) -> np.ndarray:
    """One points_world (M, 3) from several [(points_cam (N, 3), T_world_from_cam (4, 4))], voxelised."""
    if not views:
        return np.zeros((0, 3))
    pts = np.concatenate([transform_points(T, p) for p, T in views], 0)
    return voxel_down(pts, voxel_m) if voxel_m else pts
