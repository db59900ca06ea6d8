"""Spatial and depth questions are balanced yes/no per relation, on a hand-built table whose relations are
known from the object positions alone (camera looking along world +y: right = +x, behind = +y)."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from bopask.geometry import make_T
from bopask.qa.builders import depth_items, spatial_items
from bopask.qa.config import GenerateConfig
from bopask.qa.facts import view_facts
from bopask.relations.spatial import RelationConfig
from bopask.scene import Layout, SceneObject, View
from helpers_qa import K, box_model, camera_looking_at

EYE = np.array([0.0, -0.8, 0.6])
SIZE = 0.04  # every object is a 4 cm cube
# (x, y, z of the base) [m]: a row, a second row behind it, two cubes stacked on others, and one cube
# only 1 cm right of the first (left/right ambiguous with it) but clearly behind it.
BASES = [(-0.2, 0.0, 0.0), (0.0, 0.0, 0.0), (0.2, 0.0, 0.0), (-0.1, 0.15, 0.0), (0.1, 0.15, 0.0),
         (0.0, 0.0, SIZE), (0.1, 0.15, SIZE), (-0.19, 0.3, 0.0)]
AMBIGUOUS_LR = {(0, 7), (1, 5), (4, 6)}  # pairs closer than the 3 cm lateral margin along x


def table_layout() -> Layout:
    objs = [SceneObject(10 + i, i, make_T(np.eye(3), b), box_model(10 + i, (SIZE, SIZE, SIZE)))
            for i, b in enumerate(BASES)]
    view = View(0, K, 640, 480, camera_looking_at(EYE, np.array([0.0, 0.1, 0.0])), {i: i for i in range(len(objs))})
    return Layout("test/table", objs, [view])


def truth(rel: str, a: int, b: int) -> bool | None:
    """The relation from the base positions; None when within its margin (must never be asked)."""
    pa, pb = np.array(BASES[a]), np.array(BASES[b])
    ca, cb = pa + [0, 0, SIZE / 2], pb + [0, 0, SIZE / 2]  # box_model: centred in x, y, base at z = 0
    dx, dy = pb[0] - pa[0], pb[1] - pa[1]
    dd = np.linalg.norm(ca - EYE) - np.linalg.norm(cb - EYE)
    clear = {"left_of": abs(dx) > 0.03, "right_of": abs(dx) > 0.03, "in_front_of": abs(dy) > 0.03,
             "behind": abs(dy) > 0.03, "above": pa[2] != pb[2], "below": pa[2] != pb[2], "farther": abs(dd) > 0.04,
             "closer": abs(dd) > 0.04}[rel]
    if not clear:
        return None
    return {"left_of": dx > 0, "right_of": dx < 0, "in_front_of": dy > 0, "behind": dy < 0,
            "above": pa[2] >= pb[2] + SIZE - 1e-9, "below": pb[2] >= pa[2] + SIZE - 1e-9,
            "farther": dd > 0, "closer": dd < 0}[rel]


@pytest.mark.parametrize("builder", [spatial_items, depth_items])
def test_every_relation_balanced_in_every_view(builder) -> None:
    lay = table_layout()
    f = view_facts(lay, lay.views[0], None, RelationConfig())
    assert f.askable.all()
    cfg = GenerateConfig()
    n_max = cfg.max_spatial if builder is spatial_items else cfg.max_depth
    total: Counter = Counter()
    for seed in range(40):
        items = builder(f, cfg, np.random.default_rng(seed), None, [])
        assert len(items) == n_max
        gap: Counter = Counter()
        for it in items:
            t = it.target
            a, b = f.index.index(t["a"]["gt_idx"]), f.index.index(t["b"]["gt_idx"])
            assert truth(t["relation"], a, b) == t["label"], (seed, t)
            if t["relation"] in ("left_of", "right_of"):
                assert tuple(sorted((a, b))) not in AMBIGUOUS_LR
            gap[t["relation"]] += 1 if t["label"] else -1
            total[t["relation"], t["label"]] += 1
        # Plenty of clear pairs on every axis: each relation is asked exactly as often yes as no.
        assert all(v == 0 for v in gap.values()), (seed, gap)
    rels = {r for r, _ in total}
    expected = {"left_of", "right_of", "in_front_of", "behind", "above", "below"} if builder is spatial_items \
        else {"farther", "closer"}
    assert rels == expected, total  # every relation gets asked over the seeds
    for r in rels:
        assert total[r, True] == total[r, False], (r, total)


def test_a_lone_stacked_pair_is_kept_not_traded_away() -> None:
    """One stacked pair (a cube on a cube, beside a tall box it is not above): its axis has one fact only.
    Evening the axes must not trade it away for a left/right fact; it is asked, at ±1."""
    from dataclasses import replace

    shapes = [((-0.2, 0.0, 0.0), (SIZE, SIZE, 0.12)), ((0.2, 0.0, 0.0), (SIZE,) * 3), ((0.2, 0.0, SIZE), (SIZE,) * 3)]
    objs = [SceneObject(10 + i, i, make_T(np.eye(3), b), box_model(10 + i, s)) for i, (b, s) in enumerate(shapes)]
    view = View(0, K, 640, 480, camera_looking_at(EYE, np.array([0.0, 0.1, 0.0])), {i: i for i in range(3)})
    lay = Layout("test/stack", objs, [view])
    f = view_facts(lay, view, None, RelationConfig())
    cfg = replace(GenerateConfig(), max_spatial=2)  # 3 facts (2 left/right, 1 above/below), 2 asked
    asked_vertical = 0
    for seed in range(20):
        items = spatial_items(f, cfg, np.random.default_rng(seed), None, [])
        assert len(items) == 2
        gap: Counter = Counter()
        for it in items:
            gap[it.target["relation"]] += 1 if it.target["label"] else -1
            if it.target["relation"] in ("above", "below"):
                assert {it.target["a"]["gt_idx"], it.target["b"]["gt_idx"]} == {1, 2}
                asked_vertical += 1
        assert all(abs(v) <= 1 for v in gap.values()), gap
    assert asked_vertical >= 8  # drawn among the 2 of 3 in about 2/3 of the views
