"""Grasps on LM-O frame 3 (real poses; world frame from its real depth), checked against the meshes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from bopask.geometry import transform_points
from bopask.grasp.api import (
    GraspConfig,
    colliding_objects,
    colliding_objects_batch,
    grasp_candidates,
    object_grasps,
)
from bopask.grasp.nms import suppressed
from bopask.io.bop import BopDataset
from helpers_grasp import Truth, assert_rates, gripper_lattice, summarise
from helpers_layout import layout_from_frame


@pytest.fixture(scope="module")
def lmo_layout(lmo_root: Path):
    from bopask.world.plane import world_from_depth

    ds = BopDataset(lmo_root)
    fr = ds.scene("test", 2).frame(3)
    est = world_from_depth(fr.depth_m(), fr.camera.K)
    lay = layout_from_frame(fr, ds.models, est.T_world_from_cam, "depth")
    truth = Truth([trimesh.Trimesh(transform_points(o.T_world_from_model, o.model.vertices_m), o.model.faces,
                                   process=False) for o in lay.objects])
    return lay, truth


@pytest.mark.slow
def test_lmo_frame3_top5_grasps_hold_and_collide_with_nothing(lmo_layout) -> None:
    lay, truth = lmo_layout
    total, missing = summarise(lay, truth, GraspConfig())
    print("LM-O frame 3:", total, "fitting objects without a grasp:", missing)
    assert_rates(total)
    assert missing == []


def test_lmo_candidates_and_blockers_are_consistent(lmo_layout) -> None:
    lay, truth = lmo_layout
    i = next(k for k, o in enumerate(lay.objects) if o.obj_id == 8)  # the driller stands amid neighbours
    cands = grasp_candidates(lay, i)
    free = object_grasps(lay, i, cfg=GraspConfig(top_k=len(cands)))
    assert [g.score for g in cands] == sorted((g.score for g in cands), reverse=True)
    hits = colliding_objects_batch(lay, i, cands)
    assert hits == [colliding_objects(lay, i, g) for g in cands]
    assert all(colliding_objects(lay, i, g) == [] for g in free)
    # NMS among the free grasps: every free candidate is one of them or suppressed by a better one.
    T_free = np.stack([g.T_world_from_grasp for g in free])
    for g, h in zip(cands, hits, strict=True):
        if not h:
            near = suppressed(T_free, g.T_world_from_grasp[None], 0.03, 30.0)[0]
            assert near and max(f.score for f in free) >= g.score
    # Each reported blocker truly meets the gripper: some point of a 3 mm lattice filling its boxes is inside
    # that mesh or within 1 mm (the test's tolerance) + 2.6 mm (the lattice's half cell diagonal) of it.
    blocked = [(g, h) for g, h in zip(cands, hits, strict=True) if h]
    assert blocked
    for g, h in blocked[:6]:
        lat = gripper_lattice(g.T_world_from_grasp, g.width_m)
        for j in h:
            assert truth.inside(j, lat).any() or truth.distance(j, lat).min() < 0.0037
