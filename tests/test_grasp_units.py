"""Grasp building blocks against known geometry: pair scores vs. the plain-Python reference, friction
cones, NMS, gripper boxes, closing on a box, single-view completion of a cylinder, backends, a box
touching a neighbour."""

from __future__ import annotations

import numpy as np
import pytest

from bopask.errors import InputError
from bopask.grasp.antipodal import pair_scores
from bopask.grasp.api import colliding_objects, grasp_candidates, object_grasps
from bopask.grasp.collision import box_hits, lowest_z
from bopask.grasp.gripper import FRANKA_HAND, keypoints_grasp
from bopask.grasp.nms import nms
from bopask.grasp.single_view import complete_object
from bopask.scene import Layout, SceneObject, View
from helpers_grasp import friction_cone_margin
from helpers_grasp_backends import AntipodalBackend, LearnedGraspBackend, grasp_from_hand_pose
from helpers_grasp_reference import pair_scores_reference
from helpers_qa import K, camera_looking_at


def box_cloud(size: tuple[float, float, float], step: float = 0.004) -> tuple[np.ndarray, np.ndarray]:
    """Surface grid points (N, 3) and outward normals of an axis-aligned box centred at the origin."""
    h = np.asarray(size) / 2
    pts, nrm = [], []
    for ax in range(3):
        o = [k for k in range(3) if k != ax]
        u = np.arange(-h[o[0]] + step / 2, h[o[0]], step)
        v = np.arange(-h[o[1]] + step / 2, h[o[1]], step)
        uu, vv = np.meshgrid(u, v)
        for sgn in (-1, 1):
            p = np.zeros((uu.size, 3))
            p[:, o[0]], p[:, o[1]], p[:, ax] = uu.ravel(), vv.ravel(), sgn * h[ax]
            n = np.zeros_like(p)
            n[:, ax] = sgn
            pts.append(p)
            nrm.append(n)
    return np.concatenate(pts), np.concatenate(nrm)


def test_pair_scores_match_plain_python_reference() -> None:
    rng = np.random.default_rng(0)
    pa, pb = rng.normal(size=(7, 3)) * 0.03, rng.normal(size=(9, 3)) * 0.03
    na, nb = rng.normal(size=(7, 3)), rng.normal(size=(9, 3))
    na /= np.linalg.norm(na, axis=1, keepdims=True)
    nb /= np.linalg.norm(nb, axis=1, keepdims=True)
    g = np.array([0.0, 0.6, 0.8])
    ref = pair_scores_reference(pa.tolist(), na.tolist(), pb.tolist(), nb.tolist(), g.tolist(), 0.0, 0.07)
    assert np.allclose(pair_scores(pa, na, pb, nb, g, 0.0, 0.07), np.array(ref))


def test_friction_cone_at_the_limit_angle() -> None:
    mu = 0.5
    alpha = np.arctan(mu)
    c = np.array([[[0.0, 0, 0], [0.05, 0, 0]]] * 2)
    tilt = np.array([alpha * 0.9, alpha * 1.1])
    n_left = np.stack([-np.cos(tilt), np.sin(tilt), 0 * tilt], 1)  # outward at the left contact
    n = np.stack([n_left, np.tile([1.0, 0, 0], (2, 1))], 1)
    m = friction_cone_margin(c, n, mu)
    assert m[0] == pytest.approx(0.1, abs=1e-9) and m[1] == pytest.approx(-0.1, abs=1e-9)


def test_nms_merges_near_and_keeps_far_or_turned() -> None:
    T = np.tile(np.eye(4), (4, 1, 1))
    T[1, :3, 3] = [0.01, 0, 0]  # 1 cm away, same rotation → suppressed
    T[2, :3, 3] = [0.05, 0, 0]  # 5 cm away → kept
    c, s = np.cos(np.pi / 2), np.sin(np.pi / 2)
    T[3, :3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]  # turned 90° about the approach → kept
    kept = nms(T, np.array([0.9, 0.8, 0.7, 0.6]), 0.03, 30.0)
    assert kept.tolist() == [0, 2, 3]
    T[3, :3, :3] = np.diag([-1.0, -1.0, 1.0])  # turned 180°: the same grasp with fingers swapped
    assert nms(T, np.array([0.9, 0.8, 0.7, 0.6]), 0.03, 30.0).tolist() == [0, 2]


def test_gripper_boxes_keypoints_and_table() -> None:
    kp = keypoints_grasp(0.04, FRANKA_HAND)
    assert np.allclose(kp[3], [-0.02, 0, 0]) and np.allclose(kp[1], [-0.02, 0, -FRANKA_HAND.finger_length_m])
    T = np.eye(4)[None].copy()
    T[0, :3, :3] = np.diag([1.0, -1.0, -1.0])  # approach straight down
    T[0, 2, 3] = 0.03
    assert lowest_z(T, np.array([0.05]), FRANKA_HAND)[0] == pytest.approx(0.03)
    tip_left = np.array([[-0.025 - 0.005, 0, 0.03 + 0.01]])  # inside the left finger, 1 cm above its tip
    assert box_hits(T, np.array([0.05]), tip_left, FRANKA_HAND)[0].tolist() == [True, False, False, False]


def test_antipodal_backend_on_a_box_grasps_its_narrow_side() -> None:
    pts, nrm = box_cloud((0.05, 0.12, 0.10))
    grasps = AntipodalBackend(seed=3).propose(pts, nrm)
    assert grasps and all(g.width_m == pytest.approx(0.05, abs=0.004) for g in grasps[:5])
    for g in grasps[:5]:
        assert abs(g.T_world_from_grasp[0, 0]) > 0.95  # closing along the box's x (within the 18° cone)
        assert np.all(np.abs(np.abs(g.contacts_world[:, 0]) - 0.025) < 1e-6)  # on the x faces (float32 maths)
    assert [g.score for g in grasps] == sorted((g.score for g in grasps), reverse=True)
    again = AntipodalBackend(seed=3).propose(pts, nrm)
    assert all(np.array_equal(a.T_world_from_grasp, b.T_world_from_grasp) for a, b in zip(grasps, again, strict=True))


def test_single_view_completion_of_a_standing_cylinder() -> None:
    """Front half of a can seen from +x: the revolution completion puts the hidden back at radius r."""
    r, h = 0.033, 0.1
    th = np.deg2rad(np.arange(-80, 81, 3.0))
    z = np.arange(0.005, h, 0.004)
    tt, zz = np.meshgrid(th, z)
    side = np.stack([r * np.cos(tt.ravel()), r * np.sin(tt.ravel()), zz.ravel()], 1)
    gx, gy = np.meshgrid(np.arange(-r, r, 0.004), np.arange(-r, r, 0.004))
    disk = np.stack([gx.ravel(), gy.ravel()], 1)
    disk = disk[np.linalg.norm(disk, axis=1) < r - 0.002]
    top = np.column_stack([disk, np.full(len(disk), h)])
    cloud = complete_object(np.concatenate([side, top]), viewpoint=np.array([0.6, 0.0, 0.4]))
    assert cloud.primitive == "revolution"
    hidden = cloud.points[~cloud.observed]
    back = hidden[(hidden[:, 0] < -0.02) & (hidden[:, 2] < h - 0.01)]
    assert len(back) > 20
    assert np.allclose(np.linalg.norm(back[:, :2], axis=1), r, atol=0.003)


def _t_top(step: float = 0.004) -> np.ndarray:
    """Top-face grid points (N, 3) [m] of a T standing 30 mm tall: bar |x| ≤ 50 mm, |y| ≤ 10 mm; stem |x| ≤ 10 mm,
    10 ≤ y ≤ 60 mm."""
    gx, gy = np.meshgrid(np.arange(-0.05 + step / 2, 0.05, step), np.arange(-0.01 + step / 2, 0.06, step))
    xy = np.stack([gx.ravel(), gy.ravel()], 1)
    xy = xy[(np.abs(xy[:, 1]) <= 0.01) | (np.abs(xy[:, 0]) <= 0.01)]
    return np.column_stack([xy, np.full(len(xy), 0.03)])


def _off_t_m(xy: np.ndarray) -> np.ndarray:
    """(N,) [m]: how far points xy (N, 2) lie outside the T of `_t_top` in plan (0 on or inside it)."""
    def off_box(lo, hi):
        return np.linalg.norm(np.maximum(0, np.maximum(lo - xy, xy - hi)), axis=1)

    return np.minimum(off_box(np.array([-0.05, -0.01]), np.array([0.05, 0.01])),
                      off_box(np.array([-0.01, 0.01]), np.array([0.01, 0.06])))


def _overhead_seen_empty(inside, height_m: float):
    """`seen_empty` of a camera 0.6 m above (0, 0.02) looking down on an object of height_m [m] whose footprint
    inside (xy (N, 2) → (N,) bool) says, standing on the table z = 0."""
    from bopask.geometry import invert_T, make_T
    from bopask.grasp.single_view import seen_empty

    K = np.array([[600.0, 0, 100], [0, 600.0, 100], [0, 0, 1]])
    T_world_from_cam = make_T(np.diag([1.0, -1.0, -1.0]), np.array([0.0, 0.02, 0.6]))
    v, u = np.mgrid[0:200, 0:200]
    ray = np.stack([u.ravel() - 100, 100 - v.ravel()], 1) / 600  # world xy offset per metre of depth
    depth = np.where(inside([0, 0.02] + ray * (0.6 - height_m)), 0.6 - height_m, 0.6).reshape(200, 200)
    return lambda p: seen_empty(p, depth, K, invert_T(T_world_from_cam))


def test_prism_of_a_t_has_no_wall_over_its_concavities_and_grasps_its_stem() -> None:
    """A T seen from above, the table seen between its arms: its prism's hidden walls follow the T's outline
    (none over the air between the bar and the stem, where the convex hull's stood, up to 19 mm off the T), and
    an antipodal grasp closes across the 20 mm stem with both contacts on its side walls; no grasp has a
    contact off the T. Without a view (nothing seen empty) the outline stays the hull."""
    from scipy.spatial import ConvexHull

    from bopask.grasp.sampler import SamplerParams, edge_flags, sample_grasps
    from bopask.grasp.single_view import footprint_edges

    top = _t_top()
    carve = _overhead_seen_empty(lambda xy: _off_t_m(xy) == 0, 0.03)
    cloud = complete_object(top, viewpoint=np.array([0.0, 0.02, 0.6]), seen_empty_fn=carve)
    assert cloud.primitive == "prism"
    hidden = cloud.points[~cloud.observed]
    assert len(hidden) > 100 and _off_t_m(hidden[:, :2]).max() < 0.003
    a, b, _ = footprint_edges(top, carve)
    mid = (a + b) / 2
    assert np.any((np.abs(mid[:, 0]) < 0.012) & (mid[:, 1] > 0.015) & (mid[:, 1] < 0.055))  # the stem's sides
    edge = edge_flags(cloud.points, cloud.normals, 0.004, 45.0)
    gs = sample_grasps(cloud.points, cloud.normals, FRANKA_HAND, SamplerParams(), np.random.default_rng(0),
                       pair_points=~edge & cloud.supported, edge_points=edge, floor_z_m=0.002)
    assert len(gs) and _off_t_m(gs.contacts.reshape(-1, 3)[:, :2]).max() < 0.003
    c = gs.contacts
    across_stem = ((np.abs(np.abs(c[:, :, 0]) - 0.01) < 0.003).all(1) & (c[:, :, 1] > 0.012).all(1)
                   & (np.abs(gs.T_frame_from_grasp[:, 0, 0]) > 0.95))
    assert across_stem.any()
    assert len(footprint_edges(top)[0]) == len(ConvexHull(top[:, :2]).vertices)


def test_footprint_of_a_box_is_its_convex_hull_where_a_bite_is_unseen() -> None:
    """A box's top (60 × 90 mm, 40 mm tall) with 1 mm noise and missing points, and a 25 mm bite of it not
    measured (occluded, or no depth): the camera saw the box, not the table, there, so the outline stays the
    convex hull (what a box's walls stood on before concave outlines)."""
    from scipy.spatial import ConvexHull

    from bopask.grasp.single_view import footprint_edges

    rng = np.random.default_rng(1)
    gx, gy = np.meshgrid(np.arange(0.002, 0.06, 0.005), np.arange(0.002, 0.09, 0.005))
    xy = np.stack([gx.ravel(), gy.ravel()], 1) + rng.normal(0, 0.001, (gx.size, 2))
    xy = xy[(rng.random(len(xy)) > 0.15) & ~((xy[:, 0] > 0.035) & (np.abs(xy[:, 1] - 0.045) < 0.015))]
    carve = _overhead_seen_empty(lambda q: (q >= 0).all(1) & (q <= [0.06, 0.09]).all(1), 0.04)
    a, _, _ = footprint_edges(np.column_stack([xy, np.full(len(xy), 0.04)]), carve)
    assert sorted(map(tuple, a)) == sorted(map(tuple, xy[ConvexHull(xy).vertices]))


def test_learned_backend_needs_local_weights_and_converts_hand_poses(tmp_path) -> None:
    with pytest.raises(InputError, match="never downloads"):
        LearnedGraspBackend("contact_graspnet", tmp_path / "missing.pt")
    weights = tmp_path / "w.pt"
    weights.write_bytes(b"x")
    with pytest.raises(InputError, match="package"):
        LearnedGraspBackend("m2t2", weights)
    T_hand = np.eye(4)

    def predict(points, scene):
        return T_hand[None], np.array([0.04]), np.array([0.7])

    g = LearnedGraspBackend("m2t2", weights, predict).propose(np.zeros((5, 3)))[0]
    assert np.allclose(g.T_world_from_grasp[:3, 3], [0, 0, 0.1034])  # flange → fingertips (Franka TCP)
    assert np.allclose(grasp_from_hand_pose(T_hand, 0.04, 0.7).contacts_world[:, 0], [-0.02, 0.02])


def test_axis_from_normals_on_a_sliver_of_a_jar_and_not_on_a_box_face() -> None:
    """A 40° sliver of a 35 mm jar side (too short an arc for the circle fit) still fixes its axis from the
    normals; a flat box face (parallel normals) fixes none."""
    from bopask.grasp.single_view import axis_from_normals, fit_vertical_axis

    rng = np.random.default_rng(0)
    th = rng.uniform(np.deg2rad(-20), np.deg2rad(20), 300)
    z = rng.uniform(0.005, 0.09, 300)
    c = np.array([0.2, -0.1])
    n = np.stack([np.cos(th), np.sin(th), 0 * th], 1) + rng.normal(0, 0.02, (300, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    p = np.stack([c[0] + 0.035 * np.cos(th), c[1] + 0.035 * np.sin(th), z], 1) + rng.normal(0, 0.0005, (300, 3))
    assert fit_vertical_axis(p, n) is None
    assert np.linalg.norm(axis_from_normals(p, n) - c) < 0.002
    face = np.stack([np.full(300, 0.1), rng.uniform(-0.05, 0.05, 300), z], 1)
    assert axis_from_normals(face, np.tile([1.0, 0, 0], (300, 1)) + rng.normal(0, 0.02, (300, 3))) is None


def test_seen_empty_carves_what_the_camera_saw_through() -> None:
    """A camera 1 m above a table (depth 1.0 m everywhere, a hole of missing depth): a point 5 cm above the table
    is in seen-empty space, one 2 mm above it (within the noise) and one under the hole are not."""
    from bopask.geometry import invert_T, make_T
    from bopask.grasp.single_view import seen_behind, seen_empty

    K = np.array([[500.0, 0, 50], [0, 500.0, 50], [0, 0, 1]])
    depth = np.ones((100, 100))
    depth[40:60, 70:90] = 0  # missing
    R = np.diag([1.0, -1.0, -1.0])  # camera looking down, world z up
    T_world_from_cam = make_T(R, np.array([0.0, 0.0, 1.0]))
    u_hole = 80
    pts = np.array([[0.0, 0.0, 0.05], [0.0, 0.0, 0.002], [(u_hole - 50) * 0.95 / 500, 0.0, 0.05]])
    assert seen_empty(pts, depth, K, invert_T(T_world_from_cam)).tolist() == [True, False, False]
    # Under the table (5 cm behind the depth seen) a point is behind a measured surface; over the hole it is not known.
    below = pts * [1, 1, -1]
    assert seen_behind(below, depth, K, invert_T(T_world_from_cam)).tolist() == [True, False, False]
    assert not seen_behind(pts, depth, K, invert_T(T_world_from_cam)).any()


def test_revolution_only_where_its_outline_is_the_one_seen() -> None:
    """Seen from a camera 0.45 m away along −y: a 35 mm can's front half fits; a 50 mm circle through one
    face of a flattened bottle (the points cover −20°..85° of it about its axis: its outline would reach
    33 mm past the one seen) does not, unless a neighbour hides that side (`seen_behind_fn`), and the bottle
    is completed by its mirror image behind it."""
    from bopask.grasp.single_view import outline_centred

    cam = np.array([0.0, -0.45, 0.3])
    z = np.arange(0.005, 0.1, 0.004)

    def arc(r, lo_deg, hi_deg):  # angles about the axis, 0 towards the camera (−y)
        th = np.deg2rad(np.arange(lo_deg, hi_deg + 1e-9, 3.0)) - np.pi / 2
        tt, zz = np.meshgrid(th, z)
        return np.stack([r * np.cos(tt.ravel()), r * np.sin(tt.ravel()), zz.ravel()], 1)

    can = arc(0.035, -85, 85)
    assert outline_centred(can, can, np.zeros(2), cam)
    face = arc(0.05, -20, 85)
    assert not outline_centred(face, face, np.zeros(2), cam)
    assert outline_centred(face, face, np.zeros(2), cam, seen_behind_fn=lambda p: np.ones(len(p), bool))
    cloud = complete_object(face + [0, 0.05, 0], viewpoint=cam, spacing_m=0.004)
    assert cloud.primitive == "mirror"
    seen, back = cloud.points[cloud.observed], cloud.points[~cloud.observed]
    # Behind the rearmost point seen (with a reliable normal: not at the grazing end), as deep again as the face.
    assert len(back) > 50 and back[:, 1].min() > seen[:, 1].max() - 0.004
    assert abs(np.ptp(np.concatenate([seen, back])[:, 1]) - 2 * np.ptp(seen[:, 1])) < 0.004


def _seen_box(obj_id: int, size: tuple[float, float, float], centre_xy: tuple[float, float], eye: np.ndarray
              ) -> SceneObject:
    """A mesh-less box standing on the table as a camera at eye (3,) sees it: its faces turned towards it."""
    p, n = box_cloud(size)
    p = p + [centre_xy[0], centre_xy[1], size[2] / 2]
    seen = (p[:, 2] > 0.004) & (np.einsum("ij,ij->i", n, eye - p) > 0)
    return SceneObject(obj_id, 0, np.eye(4), None, p[seen], n[seen])


def test_a_grasp_into_a_touching_neighbour_is_rejected() -> None:
    """A 5 cm box seen by a camera, alone and then with a low box touching its +x face (1 mm gap): alone, its
    candidates closing along x collide with nothing; beside the neighbour the same candidates meet it (a
    finger would go into it), none is returned, and the box is still grasped across its free y faces."""
    eye = np.array([-0.3, -0.5, 0.6])
    view = View(0, K, 640, 480, camera_looking_at(eye, np.array([0.02, 0.0, 0.0])), {0: 0, 1: 0})
    box = _seen_box(1, (0.05, 0.05, 0.05), (0.0, 0.0), eye)
    neighbour = _seen_box(2, (0.06, 0.10, 0.03), (0.056, 0.0), eye)
    alone = Layout("t/box_alone", [box], [view])
    along_x = [g for g in grasp_candidates(alone, 0) if abs(g.T_world_from_grasp[0, 0]) > 0.9]
    assert along_x and all(colliding_objects(alone, 0, g) == [] for g in along_x)
    pair = Layout("t/box_beside", [box, neighbour], [view])
    assert all(colliding_objects(pair, 0, g) == [1] for g in along_x)
    got = object_grasps(pair, 0)
    assert got and all(abs(g.T_world_from_grasp[0, 0]) <= 0.9 and colliding_objects(pair, 0, g) == [] for g in got)
    assert any(abs(g.T_world_from_grasp[1, 0]) > 0.9 for g in got)
