"""Grasps on real captures (../shared/data/real) against independent truths (tests/helpers_real.py): the
mask's eroded core and the contact test of bench_real, at the level measured now (issue 14's targets,
≥ 1 grasp per holdable object and ≥ 90% of top-5 passing, are not met on graspnet1b and gqcnn)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from bopask.geometry import backproject, transform_points
from bopask.grasp.run import GraspsConfig, grasps
from bopask.io.capture import load_capture
from bopask.perception.cloud import estimate_normals
from bopask.world.capture import capture_world
from helpers_real import (
    MAX_OPENING_M,
    contact_ok,
    core_mask,
    core_world,
    erosion_px,
    masked_instances,
    min_area_rect,
)


def _one(real_root, capture: str, iid: int):
    folder = real_root / capture
    cap = load_capture(folder)
    T_wc = capture_world(cap).T_world_from_cam
    mask = dict(masked_instances(cap))[iid]
    got = {o["id"]: o for o in grasps(GraspsConfig(folder, top=5))["objects"]}[iid]["grasps"]
    return cap, np.asarray(T_wc), mask, got


def _passing(cap, T_wc: np.ndarray, m: np.ndarray, got: list) -> list[bool]:
    """Per top-5 grasp: both contacts pass the bench's contact test."""
    core_cam, _ = backproject(cap.depth_m, cap.K, core_mask(m, cap.depth_m, cap.K[0, 0]))
    span = float(np.linalg.norm(np.ptp(core_cam, 0)))
    n_tab = np.linalg.inv(T_wc)[:3, 2]
    d_tab = -float(n_tab @ np.linalg.inv(T_wc)[:3, 3])
    nrm, tree = estimate_normals(core_cam, k=20, radius=0.01), cKDTree(core_cam)
    return [all(contact_ok(c[k], c[1] - c[0], core_cam, nrm, tree, m, cap.depth_m, cap.K, n_tab, d_tab, span)
                for k in range(2)) for c in (np.asarray(g["contacts_cam"]) for g in got[:5])]


def test_sixdof_cheezit_top5_contacts_on_the_box(real_root):
    """6-DOF GraspNet's Cheez-It box: held, and every top-5 grasp's two contacts pass the bench's contact
    test (measured 3 grasps, 3/3 pass)."""
    cap, T_wc, m, got = _one(real_root, "sixdof_graspnet_demo/cheezit", 1)
    assert got
    assert all(_passing(cap, T_wc, m, got)), got


def test_graspnet1b_box_best_grasp_closes_across_its_narrow_side(real_root):
    """GraspNet-1Billion's box (id 1): the best grasp closes horizontally across the box's narrow side
    (the eroded core's narrow side plus the erosion on both sides, to 5 mm), its contacts just outside the
    core's footprint (on the walls, within 1 cm in plan) and below its top; it and most of the top 5 pass
    the bench's contact test (measured 4 grasps, 3 pass)."""
    cap, T_wc, m, got = _one(real_root, "graspnet1b_kinect/example_0000", 1)
    core_w = core_world(m, cap.depth_m, cap.K, T_wc)
    size, _ = min_area_rect(core_w[:, :2])
    z_med = float(np.median(cap.depth_m[m & (cap.depth_m > 0)]))
    erosion_m = erosion_px(z_med, cap.K[0, 0]) * z_med / cap.K[0, 0]
    assert got and size[0] <= MAX_OPENING_M
    c_w = transform_points(T_wc, np.asarray(got[0]["contacts_cam"]))
    axis = (c_w[1] - c_w[0]) / np.linalg.norm(c_w[1] - c_w[0])
    assert abs(axis[2]) < np.sin(np.deg2rad(10))
    assert abs(np.linalg.norm(c_w[1] - c_w[0]) - (size[0] + 2 * erosion_m)) < 0.005
    assert np.all(cKDTree(core_w[:, :2]).query(c_w[:, :2])[0] < 0.01)
    assert np.all(c_w[:, 2] < core_w[:, 2].max())
    ok = _passing(cap, T_wc, m, got)
    assert ok[0] and sum(ok) >= 3, ok
