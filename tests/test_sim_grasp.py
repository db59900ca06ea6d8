"""Grasp trials in MuJoCo against physics: a grasp across a box's narrow side holds, one on air fails."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

pytest.importorskip("mujoco")

from bopask.sim.build import build_scene  # noqa: E402
from bopask.sim.config import SimConfig  # noqa: E402
from bopask.sim.pieces import collision_pieces  # noqa: E402
from bopask.sim.scene import body_pose  # noqa: E402
from bopask.sim.trial import grasp_trial, rested_grasp, settle  # noqa: E402
from helpers_sim import box_layout, top_grasp  # noqa: E402


@pytest.fixture(scope="module")
def box_scene():
    return build_scene(box_layout((0.05, 0.08, 0.12)))


def test_grasp_across_narrow_side_lifts_and_survives_the_shake(box_scene) -> None:
    res = grasp_trial(box_scene, 0, top_grasp((0.0, 0.0, 0.10), 0.05))
    assert res.success, res
    assert res.lifted_m == pytest.approx(SimConfig().lift_m, abs=0.01)
    assert res.opening_m == pytest.approx(0.05, abs=0.003)  # the fingers stop at the box's 5 cm


def test_grasp_beside_the_object_closes_on_air(box_scene) -> None:
    res = grasp_trial(box_scene, 0, top_grasp((0.12, 0.0, 0.10), 0.05))
    assert not res.success
    assert res.finger_contacts == 0 and res.opening_m < 0.002 and abs(res.lifted_m) < 0.005


def test_grasp_at_the_very_top_edge_slips() -> None:
    # Fingertips 1 mm into a 3 cm tall block: the contact patch is a sliver, the shake shakes it out.
    scene = build_scene(box_layout((0.05, 0.05, 0.03)))
    res = grasp_trial(scene, 0, top_grasp((0.0, 0.0, 0.029), 0.05))
    assert not res.success


def test_too_heavy_for_five_newtons_slips() -> None:
    # 2 fingers × 5 N × μ 1 = 10 N of friction cannot hold 2 kg (19.6 N).
    cfg = SimConfig(density_kg_m3=5000.0, max_mass_kg=2.0)
    scene = build_scene(box_layout((0.05, 0.08, 0.12)), cfg=cfg)
    assert scene.object_masses_kg[0] == pytest.approx(2.0)
    assert not grasp_trial(scene, 0, top_grasp((0.0, 0.0, 0.10), 0.05)).success


def test_grasp_follows_an_object_laid_above_the_table_to_where_it_rests() -> None:
    # A 3 cm tall box annotated 2.5 cm above the table (pose errors of real datasets) falls onto it: a grasp
    # 1 cm under its annotated top would close 1.5 cm above the fallen box, but is executed on the box at rest.
    lay = box_layout((0.05, 0.08, 0.03))
    lay.objects[0].T_world_from_model[2, 3] += 0.025
    scene = build_scene(lay)
    g = top_grasp((0.0, 0.0, 0.045), 0.05)
    settle(scene)
    moved = rested_grasp(scene, 0, g).T_world_from_grasp
    assert moved[:3, 3] == pytest.approx([0.0, 0.0, 0.02], abs=0.002)
    assert moved[:3, :3] == pytest.approx(g.T_world_from_grasp[:3, :3], abs=0.01)
    res = grasp_trial(scene, 0, g)
    assert res.success, res
    assert res.opening_m == pytest.approx(0.05, abs=0.005)  # the fingers stop at the box's sides


def test_grasp_on_a_resting_object_is_not_moved(box_scene) -> None:
    g = top_grasp((0.0, 0.0, 0.10), 0.05)
    settle(box_scene)
    assert rested_grasp(box_scene, 0, g).T_world_from_grasp == pytest.approx(g.T_world_from_grasp, abs=1e-3)


@pytest.mark.slow
def test_concave_ring_is_decomposed_and_keeps_its_hole() -> None:
    from scipy.spatial import Delaunay

    ring = trimesh.creation.annulus(r_min=0.06, r_max=0.07, height=0.05, sections=48)
    pieces = collision_pieces(ring, SimConfig())
    assert len(pieces) > 8
    inside = lambda p: any(Delaunay(v).find_simplex(p) >= 0 for v, _ in pieces)  # noqa: E731
    assert not inside(np.zeros(3))  # the hole stays open
    assert inside(np.array([0.065, 0.0, 0.0])) and inside(np.array([0.0, -0.065, 0.02]))  # the wall is solid


def test_convex_box_is_one_hull() -> None:
    pieces = collision_pieces(trimesh.creation.box((0.05, 0.08, 0.12)), SimConfig())
    assert len(pieces) == 1 and pieces[0][1] == pytest.approx(0.05 * 0.08 * 0.12)


def test_a_bar_held_far_from_its_centre_swings_down_and_scores_lower() -> None:
    # A 30 cm, 0.3 kg bar across its 3 cm: at its centre the weight has no lever about the closing axis;
    # 12 cm out its torque (0.35 N·m) beats what two 5 N pads hold by friction, and the bar swings down.
    from bopask.grasp.api import GraspConfig, balance_preference, centre_of_mass_world
    from bopask.grasp.cache import GraspCache

    lay = box_layout((0.03, 0.30, 0.03))
    scene = build_scene(lay, cfg=SimConfig(density_kg_m3=0.3 / (0.03 * 0.30 * 0.03)))
    centre, end = top_grasp((0.0, 0.0, 0.02), 0.03), top_grasp((0.0, 0.12, 0.02), 0.03)

    def tilt_deg(g) -> float:  # of the bar's long axis after the trial
        res = grasp_trial(scene, 0, g)
        assert res.finger_contacts == 2, res
        return float(np.degrees(np.arcsin(abs(body_pose(scene, scene.object_body_ids[0])[2, 1]))))

    assert tilt_deg(centre) < 5.0
    assert tilt_deg(end) > 20.0
    c = centre_of_mass_world(lay, 0, GraspCache())
    assert c == pytest.approx([0.0, 0.0, 0.015], abs=1e-6)
    T = np.stack([centre.T_world_from_grasp, end.T_world_from_grasp])
    assert balance_preference(T, c, GraspConfig()) == pytest.approx([1.0, 1.0 - GraspConfig().prefer_balanced])
