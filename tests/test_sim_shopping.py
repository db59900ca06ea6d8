"""The shopping scenario: items from the shelves into the basket (bottles in the middle, the rest at the
edges), then into the goal area, checked by the items' simulated poses."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from bopask.geometry import make_T  # noqa: E402
from bopask.grasp.types import Grasp  # noqa: E402
from bopask.sim import shopping as S  # noqa: E402
from bopask.sim.build import build_scene  # noqa: E402


def test_basket_slots_put_bottles_in_the_middle_and_the_rest_at_the_edges() -> None:
    layout, roles, shelves = S.shopping_layout(seed=3, n_items=4)
    assert sorted(roles) == ["bottle", "bottle", "flat", "other"] and len(set(shelves)) == 4
    slots = S.basket_slots(layout, roles)
    (bx, by), (ix, iy) = S.BASKET_CENTER_M, S.BASKET_INNER_M
    for i, r in enumerate(roles):
        half = np.ptp(layout.objects[i].vertices_world()[:, :2], 0) / 2
        lo, hi = slots[i] - half, slots[i] + half
        assert np.all(lo >= [bx - ix / 2, by - iy / 2]) and np.all(hi <= [bx + ix / 2, by + iy / 2])  # inside
        if r == "bottle":
            assert abs(slots[i][0] - bx) < 1e-9
        else:  # EDGE_GAP_M from a ±x wall: a finger fits between
            assert min(lo[0] - (bx - ix / 2), (bx + ix / 2) - hi[0]) == pytest.approx(S.EDGE_GAP_M)
    bottles = [i for i, r in enumerate(roles) if r == "bottle"]
    assert np.linalg.norm(slots[bottles[0]] - slots[bottles[1]]) >= 0.07  # two bottles do not overlap


@pytest.mark.parametrize("seed", range(6))
def test_basket_slots_do_not_overlap(seed: int) -> None:
    """A 13 cm tea box set beside a middle bottle in x would land on it and knock it over."""
    layout, roles, _ = S.shopping_layout(seed=seed)
    slots = S.basket_slots(layout, roles)
    half = [np.ptp(o.vertices_world()[:, :2], 0) / 2 for o in layout.objects]
    for i in range(len(roles)):
        for j in range(i):
            gap = np.abs(slots[i] - slots[j]) - half[i] - half[j]
            assert gap.max() >= 0.02, (layout.objects[i].label, layout.objects[j].label, gap)  # a finger fits


def test_items_stand_on_their_shelves() -> None:
    layout, _, shelves = S.shopping_layout(seed=0)
    for obj, s in zip(layout.objects, shelves, strict=True):
        assert obj.vertices_world()[:, 2].min() == pytest.approx(S.SHELF_HEIGHTS_M[s], abs=1e-9)


def test_a_hand_through_a_shelf_is_flagged() -> None:
    layout, _, _ = S.shopping_layout(seed=0)
    scene = build_scene(layout, fixtures=S.fixtures())
    R_down = np.stack([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]], axis=1)
    shelf = next(f for f in scene.fixtures if f.name == "shelf3")
    above = Grasp(make_T(R_down, shelf.center_world + [0, 0, shelf.half_size_m[2] + 0.10]), 0.05, 1.0,
                  np.zeros((2, 3)))
    into = Grasp(make_T(R_down, shelf.center_world + [0, 0, shelf.half_size_m[2] - 0.01]), 0.05, 1.0,
                 np.zeros((2, 3)))
    assert not S.hits_fixtures(above, scene) and S.hits_fixtures(into, scene)


@pytest.mark.slow
def test_shopping_episode_moves_the_graspable_items() -> None:
    outcomes = S.run_shopping(seed=0)
    res = S.summarize_shopping(outcomes)
    assert res["items"] == 3
    bottle = next(o for o in outcomes if o.role == "bottle")
    assert bottle.in_basket and bottle.at_goal and bottle.success  # the middle slot, then the goal
    assert res["success_rate"] >= 2 / 3 - 1e-9, res
    assert all(o.success == (o.in_basket and o.at_goal) for o in outcomes)
