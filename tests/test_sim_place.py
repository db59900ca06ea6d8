"""Pick and place in MuJoCo: a carried box lands on its goal, or beside it where the goal bears nothing; a path through a can knocks it over."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from bopask.geometry import make_T, transform_points
from bopask.scene import Layout, SceneObject

pytest.importorskip("mujoco")

from bopask.grasp.types import Grasp  # noqa: E402
from bopask.sim.build import build_scene  # noqa: E402
from bopask.sim.config import SimConfig  # noqa: E402
from bopask.sim.place import pick_and_place  # noqa: E402
from bopask.sim.scene import body_pose  # noqa: E402
from helpers_sim import model_of, top_grasp  # noqa: E402


@pytest.fixture(scope="module")
def box_and_can():
    box = SceneObject(1, 0, make_T(np.eye(3), [0, 0, 0.06]), model_of(trimesh.creation.box((0.05, 0.08, 0.12)), 1))
    can = SceneObject(2, 0, make_T(np.eye(3), [0.15, 0.0, 0.05]),
                      model_of(trimesh.creation.cylinder(radius=0.033, height=0.1, sections=32), 2))
    return build_scene(Layout("test/box_and_can", [box, can], []))


def test_box_carried_over_the_can_lands_on_the_goal(box_and_can) -> None:
    path = np.array([[0, 0, 0.17], [0.15, 0.0, 0.16], [0.3, 0.0, 0.15]])  # bottom 6 cm over the can's top
    r = pick_and_place(box_and_can, 0, top_grasp((0.0, 0.0, 0.10), 0.05), path)
    assert r.success and r.grasped and r.knocked == (), r
    assert r.error_m < 0.01


def test_path_through_the_can_knocks_it_over(box_and_can) -> None:
    path = np.array([[0, 0, 0.17], [0, 0, 0.03], [0.3, 0.0, 0.03]])  # sweeps the box through the can
    r = pick_and_place(box_and_can, 0, top_grasp((0.0, 0.0, 0.10), 0.05), path)
    assert not r.success and 1 in r.knocked


@pytest.mark.slow
def test_planned_pick_and_place_on_a_synthetic_scene(synth_root) -> None:
    from bopask.sim.evaluate import dataset_layouts
    from helpers_sim import layout_place_outcomes

    layout = next(iter(dataset_layouts(synth_root, "test")))
    outcomes = layout_place_outcomes(layout, SimConfig())
    planned = [o for o in outcomes if o.planned]
    assert len(planned) >= 3
    assert sum(o.success for o in planned) >= 0.6 * len(planned), planned
    assert all(o.error_m < 0.05 for o in planned if o.success)


def test_a_bottle_set_into_a_bowl_is_lowered_onto_its_floor_and_stands() -> None:
    # The bowl's box top is its rim, 4 cm above its floor: a release there dropped the bottle, which fell.
    from bopask.sim.shopping import _catalogue_model
    from bopask.sim.trial import held

    bottle, bowl = _catalogue_model(1, "ketchup bottle"), _catalogue_model(2, "bowl")
    objs = [SceneObject(1, 0, make_T(np.eye(3), [0.0, 0.0, -bottle.vertices_m[:, 2].min()]), bottle),
            SceneObject(2, 0, make_T(np.eye(3), [0.2, 0.0, -bowl.vertices_m[:, 2].min()]), bowl)]
    scene = build_scene(Layout("test/bottle_and_bowl", objs, []))
    top = float(objs[0].vertices_world()[:, 2].max())
    rim = float(objs[1].vertices_world()[:, 2].max())
    path = np.array([[0.0, 0.0, top + 0.05], [0.2, 0.0, rim + 0.05]])
    r = pick_and_place(scene, 0, top_grasp((0.0, 0.0, top - 0.03), 0.03), path)
    assert r.grasped and r.success and r.knocked == (), r
    assert held(scene, 0) == 0  # let go, and standing upright on the bowl's floor, below its rim
    z = transform_points(body_pose(scene, scene.object_body_ids[0]), bottle.vertices_m)[:, 2]
    assert z.min() < rim - 0.02 and z.max() - z.min() == pytest.approx(np.ptp(bottle.vertices_m[:, 2]), abs=0.005)


def test_a_box_carried_over_a_cone_is_set_down_beside_it_and_stands() -> None:
    # The cone's tip bears nothing: the box is set on the nearest free table spot instead, upright.
    from bopask.sim.place import footprint_gap_m, set_down_xy
    from bopask.sim.trial import settle

    box = SceneObject(1, 0, make_T(np.eye(3), [0, 0, 0.04]), model_of(trimesh.creation.box((0.05, 0.05, 0.08)), 1))
    cone = SceneObject(2, 0, make_T(np.eye(3), [0.2, 0.0, 0.0]),
                       model_of(trimesh.creation.cone(radius=0.04, height=0.08, sections=32), 2))
    scene = build_scene(Layout("test/box_and_cone", [box, cone], []))
    path = np.array([[0.0, 0.0, 0.12], [0.2, 0.0, 0.12]])  # the box's bottom 4 cm over the cone's tip
    settle(scene)
    xy, top = set_down_xy(scene, 0, path)
    assert top == pytest.approx(0.0, abs=0.002)  # on the table ...
    assert 0.2 - xy[0] >= 0.04 + 0.025  # ... clear of the cone, on the side the path came from
    r = pick_and_place(scene, 0, top_grasp((0.0, 0.0, 0.07), 0.05), path, goal_index=1)
    assert r.success and r.grasped and not r.tipped and r.knocked == (), r
    assert r.error_m == pytest.approx(footprint_gap_m(scene, 0, 1)) and r.error_m < 0.05
    # It stands upright on the table after the trial (released over the tip, it would topple).
    z = transform_points(body_pose(scene, scene.object_body_ids[0]), box.model.vertices_m)[:, 2]
    assert z.min() == pytest.approx(0.0, abs=0.003) and np.ptp(z) == pytest.approx(0.08, abs=0.003)


def test_a_flat_top_is_kept_as_the_set_down_spot(box_and_can) -> None:
    from bopask.sim.place import set_down_xy
    from bopask.sim.trial import settle

    settle(box_and_can)
    xy, top = set_down_xy(box_and_can, 0, np.array([[0, 0, 0.2], [0.15, 0.0, 0.2]]))
    assert np.allclose(xy, [0.15, 0.0]) and top == pytest.approx(0.10, abs=0.003)  # the can's lid


def test_the_floating_hand_takes_a_grasp_whose_palm_misses_the_neighbour() -> None:
    # A post stands 9 cm beside the box: the best-ranked side grasp drives the palm through it, the top one
    # does not. plan_carry's dry runs choose the top grasp, and physics agrees: only the side grasp moves the post.
    from bopask.sim.place import plan_carry

    box = SceneObject(1, 0, make_T(np.eye(3), [0, 0, 0.04]), model_of(trimesh.creation.box((0.05, 0.05, 0.08)), 1))
    post = SceneObject(2, 0, make_T(np.eye(3), [0.0, 0.09, 0.125]),
                       model_of(trimesh.creation.cylinder(radius=0.015, height=0.25, sections=24), 2))
    goal = SceneObject(3, 0, make_T(np.eye(3), [0.3, 0.0, 0.025]), model_of(trimesh.creation.box((0.08, 0.08, 0.05)), 3))
    scene = build_scene(Layout("test/box_post_goal", [box, post, goal], []))
    R_side = np.stack([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]], axis=1)  # approach −y, from the post's side
    side = Grasp(make_T(R_side, [0.0, 0.0, 0.04]), 0.05, 1.0, np.zeros((2, 3)))
    top = top_grasp((0.0, 0.0, 0.07), 0.05)
    path = np.array([[0.0, 0.0, 0.31], [0.3, 0.0, 0.31], [0.3, 0.0, 0.10]])
    c = plan_carry(scene, 0, [side, top], path)
    assert c.grasp is top and c.posture is None
    r = pick_and_place(scene, 0, c.grasp, path, goal_index=2, spot=c.spot)
    assert r.success and r.knocked == (), r
    forced = pick_and_place(scene, 0, side, path, goal_index=2)
    assert not forced.success and 1 in forced.knocked, forced


def test_set_down_spots_rank_by_the_goal_not_a_taller_box_over_the_end() -> None:
    # A wall standing diagonally beside the cone it is not touching: its xy box holds the path's end over the
    # cone (as LM-O's driller's held the end over the duck, and spots near the driller came first, 8 cm from
    # the duck). Given the goal, the spots come nearest the goal's footprint first.
    from itertools import islice

    from scipy.spatial.transform import Rotation

    from bopask.sim.place import _object_under, footprint_m, set_down_xy, spot_candidates
    from bopask.sim.scene import posed_vertices
    from bopask.sim.trial import settle

    box = SceneObject(1, 0, make_T(np.eye(3), [0, 0, 0.04]), model_of(trimesh.creation.box((0.05, 0.05, 0.08)), 1))
    cone = SceneObject(2, 0, make_T(np.eye(3), [0.3, 0.0, 0.0]),
                       model_of(trimesh.creation.cone(radius=0.04, height=0.08, sections=32), 2))
    wall = SceneObject(3, 0, make_T(Rotation.from_euler("z", 45, degrees=True).as_matrix(), [0.24, 0.06, 0.1]),
                       model_of(trimesh.creation.box((0.3, 0.03, 0.2)), 3))
    scene = build_scene(Layout("test/box_cone_wall", [box, cone, wall], []))
    settle(scene)
    path = np.array([[0.0, 0.0, 0.3], [0.3, 0.0, 0.3]])
    assert _object_under(scene, 0, path[-1, :2]) == 2  # the wall's box holds the end

    half, cone_xy = footprint_m(scene, 0), posed_vertices(scene, 1)[:, :2]

    def gap_to_cone(xy: np.ndarray) -> float:
        return float(np.linalg.norm(np.maximum(0, np.maximum(cone_xy.min(0) - (xy + half), (xy - half) - cone_xy.max(0)))))

    gaps = [gap_to_cone(xy) for xy, _ in spot_candidates(scene, 0, path, goal_index=1)]
    assert len(gaps) > 20 and np.all(np.diff(np.round(np.array(gaps) / 0.01)) >= 0), gaps[:20]
    tol = SimConfig().place_tolerance_m
    assert max(gaps[:10]) < 0.04  # the nearest free spots: a finger's room from the cone
    # ranked by the wall's box, spots too far from the cone come among the first
    assert max(gap_to_cone(xy) for xy, _ in islice(spot_candidates(scene, 0, path), 10)) > tol
    xy, top = set_down_xy(scene, 0, path, goal_index=1)
    assert top == pytest.approx(0.0, abs=0.002) and gap_to_cone(xy) < tol
