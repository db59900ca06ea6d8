"""Robust object clouds on real captures (../shared/data/real): their extents against the mask's eroded
core, measured independently (tests/helpers_real.py), and depth coverage of transparent objects."""

from __future__ import annotations

import numpy as np
import pytest

from bopask.geometry import transform_points
from bopask.io.capture import load_capture
from bopask.perception.cloud import robust_object_cloud
from bopask.world.capture import capture_world, support_plane_cam
from helpers_real import core_world, extents, masked_instances, min_area_rect

pytestmark = pytest.mark.slow

SOURCES = ("sixdof_graspnet_demo", "gqcnn_primesense", "graspnet1b_kinect")


@pytest.mark.parametrize("source", SOURCES)
def test_robust_clouds_match_the_mask_core(real_root, source):
    """Every masked object's cloud spans its eroded mask core (off the table) to 1.5 cm (both sides on the
    table, and the height)."""
    errs = []
    for folder in sorted((real_root / source).glob("*/mask.png")):
        cap = load_capture(folder.parent)
        T_wc = capture_world(cap).T_world_from_cam
        for iid, m in masked_instances(cap):
            core_w = core_world(m, cap.depth_m, cap.K, T_wc)
            _, axes = min_area_rect(core_w[:, :2])
            cloud = robust_object_cloud(cap.depth_m, cap.K, m, support_plane_cam(T_wc))
            got = extents(transform_points(T_wc, cloud.points_cam), axes)
            errs.append((folder.parent.name, iid, float(np.abs(got - extents(core_w, axes)).max())))
    assert errs
    worst = max(errs, key=lambda e: e[2])
    assert worst[2] <= 0.015, worst


def test_transparent_objects_have_unreliable_depth(real_root, tmp_path):
    """ClearGrasp's transparent objects: raw depth is missing on a quarter of their interior (it is there on
    the painted copies, depth_opaque.npy): robust_object_cloud reports it, on the raw depth only."""
    from bopask.world.capture import MIN_CORE_COVERAGE
    from helpers_real import transparent_capture

    folder = real_root / "cleargrasp_real_d435" / "000000123"
    cap = load_capture(transparent_capture(folder, tmp_path))
    opaque = np.nan_to_num(np.load(folder / "depth_opaque.npy").astype(np.float32))
    plane = support_plane_cam(capture_world(cap).T_world_from_cam)
    for _, m in masked_instances(cap):
        assert robust_object_cloud(cap.depth_m, cap.K, m, plane).core_coverage < MIN_CORE_COVERAGE
        assert robust_object_cloud(opaque, cap.K, m, plane).core_coverage >= MIN_CORE_COVERAGE


def test_grasps_flag_transparent_objects(real_root, tmp_path):
    """`grasps` on ClearGrasp's transparent objects: each is flagged, with its depth coverage and a reason,
    and given no grasp."""
    from bopask.grasp.run import GraspsConfig, grasps
    from helpers_real import transparent_capture

    res = grasps(GraspsConfig(transparent_capture(real_root / "cleargrasp_real_d435" / "000000123", tmp_path)))
    assert res["objects"]
    for o in res["objects"]:
        assert o["flagged"] and not o["grasps"], o
        assert o["reason"].startswith("unreliable depth") and 0 < o["depth_coverage"] < 1, o
