"""Lifting 2D answers to 3D against known geometry: projected keypoints of a known grasp come back as it."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from bopask.geometry import invert_T, is_rotation, make_T, project, transform_points
from bopask.grasp.gripper import FRANKA_HAND, keypoints_2d
from bopask.grasp.lift import lift_grasp
from bopask.render import render_instance
from bopask.sim.lift import lift_path
from helpers_sim import R_TOP_DOWN, box_layout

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


def grasp_frame(approach: np.ndarray, closing: np.ndarray) -> np.ndarray:
    z = approach / np.linalg.norm(approach)
    x = closing - (closing @ z) * z
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


# Known grasps on the box: (approach, closing axis, origin [m], width [m]).
GRASPS = {
    "top": ([0, 0, -1.0], [1.0, 0, 0], [0, 0, 0.10], 0.05),  # across the 5 cm side, tips 2 cm below the top
    "side": ([0, 1.0, 0], [1.0, 0, 0], [0, 0, 0.08], 0.05),  # horizontal, away from the camera
    "side_tilted_closing": ([0, 1.0, 0], [1.0, 0, 0.8], [0, 0, 0.07], 0.064),  # closing axis 39° off horizontal
    "oblique": ([0, 1.0, -1.0], [1.0, 0, 0], [0, 0, 0.09], 0.05),  # from above at 45°
    "toward_camera": ([0.0, -1.0, 0], [1.0, 0, 0.3], [0, 0, 0.08], 0.052),  # palm beyond the box, tilted closing
}


def answer_points(T_wc: np.ndarray, T_wg: np.ndarray, width: float, round_px: bool) -> np.ndarray:
    pts = keypoints_2d(invert_T(T_wc) @ T_wg, width, K, FRANKA_HAND)
    uv = np.array([pts[k] for k in ("center", "left_base", "right_base", "left_tip", "right_tip")])
    return np.round(uv) if round_px else uv  # a model writes whole pixels


@pytest.mark.parametrize("round_px", [False, True])
@pytest.mark.parametrize("name", list(GRASPS))
def test_lifted_keypoints_give_back_the_grasp(name: str, round_px: bool) -> None:
    T_wc = camera_45deg()
    approach, closing, origin, width = GRASPS[name]
    T_wg = make_T(grasp_frame(np.array(approach, float), np.array(closing, float)), origin)
    g = lift_grasp(answer_points(T_wc, T_wg, width, round_px), box_depth(T_wc), K, T_wc, FRANKA_HAND)
    assert g is not None
    T = g.T_world_from_grasp
    # Across the view ray the origin is fixed by the pixels; along it, only by the surface seen between
    # the tips (plus half the width): on the side grasp the tips reach 5 cm behind the front face.
    ray = T_wg[:3, 3] - T_wc[:3, 3]
    ray /= np.linalg.norm(ray)
    err = T[:3, 3] - T_wg[:3, 3]
    assert np.linalg.norm(err - (err @ ray) * ray) < 0.01
    assert abs(err @ ray) < 0.04
    assert np.degrees(np.arccos(min(1.0, abs(T[:3, 0] @ T_wg[:3, 0])))) < 6  # closing axis (either sign)
    assert np.degrees(np.arccos(min(1.0, T[:3, 2] @ T_wg[:3, 2]))) < 6  # approach
    assert g.width_m == pytest.approx(width, abs=0.005)
    np.testing.assert_allclose(g.contacts_world[1] - g.contacts_world[0], T[:3, 0] * g.width_m, atol=1e-9)


def test_occluder_depth_is_kept_out_by_the_object_mask() -> None:
    # A wall between the camera and the box hides the tips' midpoint: the box's own visible pixels
    # (its mask) give its depth instead.
    T_wc = camera_45deg()
    approach, closing, origin, width = GRASPS["top"]
    T_wg = make_T(grasp_frame(np.array(approach, float), np.array(closing, float)), origin)
    uv = answer_points(T_wc, T_wg, width, True)
    depth = box_depth(T_wc)
    mask = depth > 0
    u, v = np.round((uv[3] + uv[4]) / 2).astype(int)
    occluded = depth.copy()
    occluded[v - 6:v + 7, u - 6:u + 7] = 0.3  # a post 30 cm from the camera
    mask[v - 6:v + 7, u - 6:u + 7] = False
    near = lift_grasp(uv, occluded, K, T_wc, FRANKA_HAND)
    g = lift_grasp(uv, occluded, K, T_wc, FRANKA_HAND, mask)
    assert near is not None and np.linalg.norm(near.T_world_from_grasp[:3, 3] - T_wg[:3, 3]) > 0.1
    assert g is not None and np.linalg.norm(g.T_world_from_grasp[:3, 3] - T_wg[:3, 3]) < 0.03


def test_lifted_top_and_side_grasps_hold_in_physics() -> None:
    pytest.importorskip("mujoco")
    from bopask.sim.build import build_scene
    from bopask.sim.trial import grasp_trial

    T_wc = camera_45deg()
    scene = build_scene(box_layout(BOX))
    for name in ("top", "side"):
        approach, closing, origin, width = GRASPS[name]
        T_wg = make_T(grasp_frame(np.array(approach, float), np.array(closing, float)), origin)
        g = lift_grasp(answer_points(T_wc, T_wg, width, True), box_depth(T_wc), K, T_wc, FRANKA_HAND)
        assert grasp_trial(scene, 0, g).success, name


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


def test_path_ends_come_back_over_their_objects() -> None:
    # A planned path: from 5 cm over a 12 cm box at the origin up and over to 5 cm over a can at x = 0.3.
    T_wc = camera_45deg()
    path = np.array([[0.0, 0.0, 0.17], [0.1, 0.05, 0.26], [0.2, 0.05, 0.24], [0.3, 0.0, 0.15]])
    uv = project(transform_points(invert_T(T_wc), path), K)
    lifted = lift_path(uv, K, T_wc, ends_xy=np.array([[0.0, 0.0], [0.3, 0.0]]))
    np.testing.assert_allclose(lifted[[0, -1]], path[[0, -1]], atol=1e-9)
    assert np.all(lifted[1:-1, 2] > 0.15) and np.all(lifted[1:-1, 2] < 0.17)  # between the ends' heights
    flat = lift_path(uv, K, T_wc)  # the fixed 20 cm plane puts the 15 cm end several cm off
    assert np.linalg.norm(flat[-1, :2] - path[-1, :2]) > 0.04


@pytest.mark.parametrize("name", list(GRASPS))
def test_grasp_frame_is_a_rotation_with_the_asked_axes(name: str) -> None:
    """The frames every test above builds: proper rotations, z along the approach, x in the plane of the
    closing axis and the approach (the component of the closing axis across the approach)."""
    approach, closing, _, _ = (np.array(v, float) for v in GRASPS[name])
    R = grasp_frame(approach, closing)
    assert is_rotation(R, tol=1e-9)
    np.testing.assert_allclose(R[:, 2], approach / np.linalg.norm(approach), atol=1e-12)
    assert R[:, 0] @ closing > 0 and abs(np.cross(approach, closing) @ R[:, 0]) < 1e-12
    np.testing.assert_allclose(grasp_frame(np.array([0, 0, -1.0]), np.array([1.0, 0, 0])), R_TOP_DOWN, atol=1e-12)
