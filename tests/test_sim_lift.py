"""Lifting 2D answers to 3D against known geometry: projected keypoints of a known grasp come back as it."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from bopask.geometry import invert_T, make_T, project, rotation_between, transform_points
from bopask.grasp.gripper import FRANKA_HAND, keypoints_2d
from bopask.render import render_instance
from bopask.sim.lift import lift_grasp, lift_path

K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])
BOX = (0.05, 0.08, 0.12)  # resting on the table at the origin


def camera_45deg() -> np.ndarray:
    """T_world_from_cam of a camera 0.6 m from the box, looking down at 45° (OpenCV axes)."""
    eye = np.array([0.0, -0.42, 0.48])
    z = -eye / np.linalg.norm(eye) + [0, 0, 0.06 / 0.64]
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    return make_T(np.stack([x, np.cross(z, x), z], axis=1), eye)


def box_depth(T_world_from_cam: np.ndarray) -> np.ndarray:
    mesh = trimesh.creation.box(BOX)
    verts_world = np.asarray(mesh.vertices) + [0, 0, BOX[2] / 2]
    verts_cam = transform_points(invert_T(T_world_from_cam), verts_world)
    return render_instance(verts_cam, np.asarray(mesh.faces), K, 640, 480).depth_m


@pytest.mark.parametrize("approach", ["top", "side"])
def test_lifted_keypoints_give_back_the_grasp(approach: str) -> None:
    T_wc = camera_45deg()
    if approach == "top":  # across the 5 cm side, tips 2 cm below the top
        R = np.stack([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]], axis=1)
        T_wg, width = make_T(R, [0, 0, 0.10]), 0.05
    else:  # horizontal approach along +y (away from the camera), closing across x
        R = np.stack([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]], axis=1)
        T_wg, width = make_T(R, [0, 0, 0.08]), 0.05
    pts = keypoints_2d(invert_T(T_wc) @ T_wg, width, K, FRANKA_HAND)
    uv = np.array([pts[k] for k in ("center", "left_base", "right_base", "left_tip", "right_tip")])
    g = lift_grasp(uv, box_depth(T_wc), K, T_wc, FRANKA_HAND)
    assert g is not None
    assert np.linalg.norm(g.T_world_from_grasp[:3, 3] - T_wg[:3, 3]) < 0.04  # along the view ray, mostly
    assert abs(g.T_world_from_grasp[:3, 0] @ T_wg[:3, 0]) > 0.999  # closing axis (either sign)
    assert g.T_world_from_grasp[:3, 2] @ T_wg[:3, 2] > 0.999  # approach
    assert g.width_m == pytest.approx(width, abs=0.003)


def test_lifted_top_grasp_holds_in_physics() -> None:
    pytest.importorskip("mujoco")
    from bopask.sim.scene import build_scene
    from bopask.sim.trial import grasp_trial
    from test_sim_grasp import box_layout

    T_wc = camera_45deg()
    R = np.stack([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]], axis=1)
    pts = keypoints_2d(invert_T(T_wc) @ make_T(R, [0, 0, 0.10]), 0.05, K, FRANKA_HAND)
    uv = np.array([pts[k] for k in ("center", "left_base", "right_base", "left_tip", "right_tip")])
    g = lift_grasp(uv, box_depth(T_wc), K, T_wc, FRANKA_HAND)
    assert grasp_trial(build_scene(box_layout(BOX)), 0, g).success


def test_grasp_center_without_depth_is_not_lifted() -> None:
    T_wc = camera_45deg()
    uv = np.full((5, 2), 5.0) + np.arange(5)[:, None]
    assert lift_grasp(uv, np.zeros((480, 640)), K, T_wc, FRANKA_HAND) is None


def test_path_points_meet_the_20cm_plane() -> None:
    T_wc = camera_45deg()
    path = np.array([[0.0, 0.0, 0.2], [0.1, 0.05, 0.2], [0.2, -0.1, 0.2]])
    uv = project(transform_points(invert_T(T_wc), path), K)
    np.testing.assert_allclose(lift_path(uv, K, T_wc), path, atol=1e-9)
    assert lift_path(uv[:1], K, T_wc) is None
    sky = np.array([[320.0, -2000.0], [320.0, -2000.0]])  # rays above the horizon never come down to 20 cm
    assert lift_path(sky, K, T_wc) is None


def test_rotation_helper_consistency() -> None:
    # The top-down frame used above is a proper rotation taking world −z to the approach.
    R = np.stack([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]], axis=1)
    np.testing.assert_allclose(R @ [0, 0, 1], rotation_between(np.array([0, 0, 1.0]), np.array([0, 0, -1.0])) @ [0, 0, 1])
