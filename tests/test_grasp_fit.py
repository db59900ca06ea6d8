"""fit_grasp: a grasp's 5 keypoints fitted back; a guess that projects no finite points is no fit (not a crash)."""

from __future__ import annotations

import numpy as np

from bopask.geometry import make_T, project, transform_points
from bopask.grasp.gripper import FRANKA_HAND, keypoints_grasp
from bopask.grasp.lift import fit_grasp

K = np.array([[500.0, 0, 160], [0, 500.0, 120], [0, 0, 1]])


def test_a_grasp_fits_its_own_keypoints() -> None:
    T = make_T(np.eye(3), np.array([0.02, -0.01, 0.6]))
    uv = project(transform_points(T, keypoints_grasp(0.05, FRANKA_HAND)), K)
    T_fit, width, rms = fit_grasp(uv, K, T, 0.05, FRANKA_HAND)
    assert rms < 1e-6 and abs(width - 0.05) < 1e-9 and np.allclose(T_fit, T, atol=1e-9)


def test_a_guess_in_the_camera_plane_is_no_fit() -> None:
    """Its origin at depth 0: every residual is inf or nan, which least_squares refuses with a ValueError."""
    T0 = make_T(np.eye(3), np.zeros(3))
    uv = np.array([[100.0, 100], [120, 100], [110, 90], [100, 80], [120, 80]])
    T_fit, width, rms = fit_grasp(uv, K, T0, 0.05, FRANKA_HAND)
    assert rms == float("inf") and width == 0.05 and np.array_equal(T_fit, T0)
