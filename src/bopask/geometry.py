"""Rigid transforms, pinhole projection and back-projection, vectorised over points.

Conventions (SPEC): camera frame is OpenCV (x right, y down, z forward); pixel (u, v) with
u = fx·x/z + cx (column), v = fy·y/z + cy (row); transforms are 4x4 `T_a_from_b` with p_a = T · p_b.
"""

from __future__ import annotations

import numpy as np


def make_T(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """4x4 transform from a rotation (3, 3) and a translation (3,) [m]."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def invert_T(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform (4, 4) or a batch (..., 4, 4)."""
    R = T[..., :3, :3]
    t = T[..., :3, 3]
    Ti = np.zeros_like(T)
    Rt = np.swapaxes(R, -1, -2)
    Ti[..., :3, :3] = Rt
    Ti[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, t)
    Ti[..., 3, 3] = 1.0
    return Ti


def transform_points(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply T (4, 4) to points (N, 3); returns (N, 3)."""
    return points @ T[:3, :3].T + T[:3, 3]


def transform_directions(T: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """Rotate directions (N, 3) by T's rotation; returns (N, 3)."""
    return dirs @ T[:3, :3].T


def centred_K(f_px: float, width_px: int, height_px: int) -> np.ndarray:
    """Intrinsics K (3, 3) with square pixels of focal length f_px [px] and the principal point at the
    centre of a width_px x height_px image."""
    return np.array([[f_px, 0.0, width_px / 2.0], [0.0, f_px, height_px / 2.0], [0.0, 0.0, 1.0]])


def project(points_cam: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Pinhole projection of points_cam (N, 3) [m] with K (3, 3); returns uv_px (N, 2).

    Points at or behind the camera (z <= 0) give NaN.
    """
    z = points_cam[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = K[0, 0] * points_cam[:, 0] / z + K[0, 2]
        v = K[1, 1] * points_cam[:, 1] / z + K[1, 2]
    uv = np.stack([u, v], axis=1)
    uv[z <= 0] = np.nan
    return uv


def pixel_rays(K: np.ndarray, uv_px: np.ndarray) -> np.ndarray:
    """Camera-frame ray directions (N, 3) with z = 1 through pixels uv_px (N, 2)."""
    x = (uv_px[:, 0] - K[0, 2]) / K[0, 0]
    y = (uv_px[:, 1] - K[1, 2]) / K[1, 1]
    return np.stack([x, y, np.ones_like(x)], axis=1)


def backproject(depth_m: np.ndarray, K: np.ndarray, mask: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Depth image (H, W) [m] → points_cam (N, 3) [m] and their pixels uv_px (N, 2) int.

    Pixels with depth 0, NaN or inf, or outside `mask` (H, W) bool, are dropped.
    """
    valid = np.isfinite(depth_m) & (depth_m > 0)
    if mask is not None:
        valid &= mask
    v, u = np.nonzero(valid)
    z = depth_m[v, u].astype(np.float64)
    x = (u - K[0, 2]) * z / K[0, 0]
    y = (v - K[1, 2]) * z / K[1, 1]
    return np.stack([x, y, z], axis=1), np.stack([u, v], axis=1)


def depth_to_points_image(depth_m: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Organised cloud (H, W, 3) [m] of a depth image; invalid pixels are NaN."""
    H, W = depth_m.shape
    v, u = np.mgrid[0:H, 0:W]
    z = np.where(np.isfinite(depth_m) & (depth_m > 0), depth_m, np.nan).astype(np.float64)
    return np.stack([(u - K[0, 2]) * z / K[0, 0], (v - K[1, 2]) * z / K[1, 1], z], axis=-1)


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix [v]x (3, 3) of v (3,): skew(v) @ w == np.cross(v, w)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rodrigues rotation (3, 3) taking unit vector a (3,) onto unit vector b (3,)."""
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    v = np.cross(a, b)
    s = np.linalg.norm(v)
    c = float(np.dot(a, b))
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        # Antiparallel: rotate by pi about any axis perpendicular to a.
        axis = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(a, [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    k = v / s
    Kx = skew(k)
    return np.eye(3) + s * Kx + (1 - c) * (Kx @ Kx)


def is_rotation(R: np.ndarray, tol: float = 1e-3) -> bool:
    """True when R (3, 3) is a proper rotation: singular values within tol of 1, determinant > 0."""
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        return False
    # ||RᵀR − I||_F <= tol(2 − tol) bounds every singular value within tol of 1: no SVD needed then.
    if np.linalg.norm(R.T @ R - np.eye(3)) <= tol * (2 - tol):
        return bool(np.linalg.det(R) > 0)
    sv = np.linalg.svd(R, compute_uv=False)
    return bool(np.all(np.abs(sv - 1.0) <= tol) and np.linalg.det(R) > 0)


def box_corners(bbox_min: np.ndarray, bbox_size: np.ndarray) -> np.ndarray:
    """The 8 corners (8, 3) of an axis-aligned box, in SPEC order.

    The 4 of the face at min z first, then the 4 at max z, each as (x−,y−), (x+,y−), (x+,y+), (x−,y+).
    """
    lo = np.asarray(bbox_min, dtype=float)
    hi = lo + np.asarray(bbox_size, dtype=float)
    xy = [(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])]
    return np.array([[x, y, z] for z in (lo[2], hi[2]) for x, y in xy])
