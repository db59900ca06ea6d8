"""The Panda arm in MuJoCo: IK against known poses, arm grasp trials and pick-and-place against physics."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from bopask.errors import InputError
from bopask.geometry import make_T
from bopask.scene import Layout, SceneObject

pytest.importorskip("mujoco")
pytest.importorskip("mink")

from bopask.sim.panda import ARM_PACKAGE, Q_HOME, panda_urdf  # noqa: E402

pytestmark = pytest.mark.skipif(panda_urdf() is None,
                                reason=f"the Panda arm model comes with the `{ARM_PACKAGE}` package, not installed")

from bopask.sim.build import build_scene  # noqa: E402
from bopask.sim.config import SimConfig  # noqa: E402
from bopask.sim.ik import POSITION_TOL_M, ROTATION_TOL_DEG, pose_error  # noqa: E402
from bopask.sim.place import pick_and_place  # noqa: E402
from bopask.sim.trial import grasp_trial  # noqa: E402
from helpers_sim import R_TOP_DOWN, box_layout, model_of, top_grasp  # noqa: E402


@pytest.fixture(scope="module")
def arm_box_scene():
    return build_scene(box_layout((0.05, 0.08, 0.12)), cfg=SimConfig(arm="mink"))


def tcp_world(scene) -> np.ndarray:
    import mujoco

    sid = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_SITE, "grasp")
    return make_T(np.array(scene.data.site_xmat[sid]).reshape(3, 3), scene.data.site_xpos[sid])


def test_home_pose_puts_the_tcp_where_franka_documents_it(arm_box_scene) -> None:
    # Franka's "ready" pose: flange at (0.307, 0, 0.590) m from the base, pointing down; TCP 103.4 mm below.
    rig = arm_box_scene.driver
    T_base_from_tcp = np.linalg.inv(rig.T_world_from_base) @ rig.ik.forward(Q_HOME)
    assert T_base_from_tcp[:3, 3] == pytest.approx([0.307, 0.0, 0.590 - 0.1034], abs=0.002)
    assert T_base_from_tcp[:3, 2] == pytest.approx([0, 0, -1], abs=1e-3)


def test_ik_reaches_a_top_down_pose_and_not_one_out_of_reach(arm_box_scene) -> None:
    ik = arm_box_scene.driver.ik
    T = make_T(R_TOP_DOWN, [0.05, 0.1, 0.15])
    sol = ik.solve(T, Q_HOME)
    assert sol.converged
    pos, rot = pose_error(ik.forward(sol.q), T)
    assert pos < 1e-3 and rot < 0.5 and pos < POSITION_TOL_M and rot < ROTATION_TOL_DEG
    lo, hi = ik.model.jnt_range.T
    assert np.all(sol.q >= lo - 1e-6) and np.all(sol.q <= hi + 1e-6)
    far = ik.solve(make_T(R_TOP_DOWN, [1.0, 0.0, 0.1]), Q_HOME)  # 1.5 m from the base: the Panda reaches 0.855 m
    assert not far.converged and far.position_error_m > 0.3


def test_arm_grasp_on_a_box_holds_and_the_hand_tracks_its_target(arm_box_scene) -> None:
    res = grasp_trial(arm_box_scene, 0, top_grasp((0.0, 0.0, 0.10), 0.05))
    assert res.success and res.reachable, res
    assert res.lifted_m == pytest.approx(SimConfig().lift_m, abs=0.01)
    assert res.opening_m == pytest.approx(0.05, abs=0.003)
    pos, rot = pose_error(tcp_world(arm_box_scene), arm_box_scene.driver.T_target)
    assert pos < 0.002 and rot < 1.0  # the physical hand sits where IK sent it


def test_arm_grasp_beside_the_box_closes_on_air(arm_box_scene) -> None:
    res = grasp_trial(arm_box_scene, 0, top_grasp((0.12, 0.0, 0.10), 0.05))
    assert not res.success and res.reachable
    assert res.finger_contacts == 0 and res.opening_m < 0.002 and abs(res.lifted_m) < 0.005


@pytest.mark.slow
def test_grasp_out_of_the_arms_reach_is_reported_unreachable(arm_box_scene) -> None:
    # The base stands 0.5 m from the box: a grasp 1.2 m further on cannot be reached.
    res = grasp_trial(arm_box_scene, 0, top_grasp((1.2, 0.0, 0.10), 0.05))
    assert not res.success and not res.reachable


def test_arm_carries_a_box_over_a_can_to_the_goal() -> None:
    box = SceneObject(1, 0, make_T(np.eye(3), [0, 0, 0.06]), model_of(trimesh.creation.box((0.05, 0.08, 0.12)), 1))
    can = SceneObject(2, 0, make_T(np.eye(3), [0.15, 0.0, 0.05]),
                      model_of(trimesh.creation.cylinder(radius=0.033, height=0.1, sections=32), 2))
    scene = build_scene(Layout("test/box_and_can", [box, can], []), cfg=SimConfig(arm="mink"))
    path = np.array([[0, 0, 0.17], [0.15, 0.0, 0.16], [0.3, 0.0, 0.15]])
    r = pick_and_place(scene, 0, top_grasp((0.0, 0.0, 0.10), 0.05), path)
    assert r.success and r.grasped and r.reachable and r.knocked == (), r
    assert r.error_m < 0.01


@pytest.mark.slow
def test_planned_arm_pick_and_place_on_a_synthetic_scene(synth_root) -> None:
    from bopask.sim.evaluate import dataset_layouts
    from helpers_sim import layout_place_outcomes

    layout = next(iter(dataset_layouts(synth_root, "test")))
    arm = [o for o in layout_place_outcomes(layout, SimConfig(arm="mink")) if o.planned]
    floating = [o for o in layout_place_outcomes(layout, SimConfig()) if o.planned]
    assert len(arm) == len(floating) >= 3
    # Grasps and arm postures are chosen so that the links stay clear and every motion is reachable.
    assert all(o.reachable for o in arm), arm
    assert sum(o.success for o in arm) >= sum(o.success for o in floating) - 1, (arm, floating)
    assert all(o.error_m < 0.05 and not o.knocked for o in arm if o.success)


def test_grasp_summary_reports_reachability() -> None:
    from bopask.sim.evaluate import ObjectOutcome, summarize

    o = lambda top1, top5, reach: ObjectOutcome("l", 1, 0, 5, top1, top5, True, reach, True)  # noqa: E731
    res = summarize([o(True, True, True), o(False, True, True), o(False, False, False), o(False, False, None)])
    assert res["objects"] == 4 and res["top1_success_rate"] == 0.25 and res["top5_success_rate"] == 0.5
    assert res["unreachable"] == 1 and res["reachable_objects"] == 2 and res["baseline_unreachable"] == 0
    assert res["top1_success_rate_reachable"] == 0.5 and res["top5_success_rate_reachable"] == 1.0


def test_unknown_arm_method_is_bad_input() -> None:
    with pytest.raises(InputError, match="--arm must be none, mink or komo, got 'ur5'"):
        SimConfig(arm="ur5")


@pytest.mark.slow
def test_komo_ik_and_grasp_trial_or_a_clear_refusal() -> None:
    from bopask.sim.komo import komo_available

    if not komo_available():
        with pytest.raises(InputError, match="robotic"):
            build_scene(box_layout((0.05, 0.08, 0.12)), cfg=SimConfig(arm="komo"))
        pytest.skip("the RAI `robotic` package (KOMO) is not installed: --arm komo refuses, as checked")
    scene = build_scene(box_layout((0.05, 0.08, 0.12)), cfg=SimConfig(arm="komo"))
    ik = scene.driver.ik
    q = np.array([0.3, -0.2, 0.1, -2.0, 0.2, 1.9, 0.3])
    # RAI's Panda and the URDF's are one arm: the gripper-to-grasp offset measured at home holds elsewhere.
    T_rai = scene.driver.T_world_from_base @ ik.gripper_pose(q) @ ik.T_gripper_from_grasp
    assert pose_error(ik.forward(q), T_rai)[0] < 1e-4
    T = make_T(R_TOP_DOWN, [0.05, 0.1, 0.15])
    sol = ik.solve(T, Q_HOME)
    assert sol.converged and pose_error(ik.forward(sol.q), T)[0] < 1e-3
    assert grasp_trial(scene, 0, top_grasp((0.0, 0.0, 0.10), 0.05)).success
    assert not grasp_trial(scene, 0, top_grasp((0.12, 0.0, 0.10), 0.05)).success
