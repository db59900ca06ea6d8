"""SPEC's world frame from a support plane seen in the camera frame, as BOP-Ask builds it.

z = plane normal towards the camera (Rodrigues rotation of the normal onto +z); x = first principal
axis of the plane points projected on the plane (the dominant table edge), signed to point along the
camera's +x; origin on the plane at the median height of its points, under the camera (camera at x = y = 0).
"""

from __future__ import annotations

import numpy as np

from bopask.geometry import make_T, rotation_between

Z_UP = np.array([0.0, 0.0, 1.0])


def signed_towards_camera(n: np.ndarray, d: float) -> tuple[np.ndarray, float]:
    """Plane (n, d) with the sign that puts the camera origin on its positive side (d > 0)."""
    return (n, d) if d >= 0 else (-n, -d)


def yaw_axis(xy: np.ndarray, prefer: np.ndarray) -> np.ndarray:
    """Unit principal axis (2,) of planar points xy (N, 2), signed to have a positive dot with prefer (2,)."""
    q = xy - xy.mean(0)
    _, vecs = np.linalg.eigh(q.T @ q)
    e = vecs[:, 1]
    return -e if e @ prefer < 0 else e


def world_from_plane(normal_cam: np.ndarray, points_cam: np.ndarray) -> tuple[np.ndarray, float]:
    """T_world_from_cam (4, 4) and camera height [m] from the plane's unit normal (3,) in the camera frame
    (pointing to the camera's side) and the plane's points (N, 3) [m] in the camera frame.
    """
    R_up = rotation_between(normal_cam, Z_UP)
    q = points_cam @ R_up.T
    cam_x = R_up[:2, 0]
    e = yaw_axis(q[:, :2], cam_x if np.linalg.norm(cam_x) > 1e-6 else np.array([1.0, 0.0]))
    c, s = e
    R_yaw = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # rotates e onto +x
    R = R_yaw @ R_up
    z0 = float(np.median(q[:, 2]))
    return make_T(R, np.array([0.0, 0.0, -z0])), -z0
