"""Readers and renderer against BOP's own annotations on the real LM-O sample (scene 2, 12 frames)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bopask.geometry import box_corners, is_rotation, project, transform_points
from bopask.io.bop import BopDataset
from bopask.render import render_instance


def lmo_instances(root: Path):
    ds = BopDataset(root)
    for fr in ds.scene("test", 2).frames():
        for inst in fr.instances:
            yield ds, fr, inst


def test_reader_sees_the_sample(lmo_root: Path) -> None:
    ds = BopDataset(lmo_root)
    assert ds.splits() == ["test"] and ds.scene_ids("test") == [2]
    sc = ds.scene("test", 2)
    assert sc.im_ids == [3, 58, 136, 258, 402, 499, 611, 737, 791, 883, 982, 1131]
    assert ds.models.obj_ids == [1, 5, 6, 8, 9, 10, 11, 12]
    fr = sc.frame(3)
    assert fr.has_depth and not fr.has_masks() and (fr.camera.width, fr.camera.height) == (640, 480)
    assert [f.has_depth for f in sc.frames()].count(True) == 1
    depth = fr.depth_m()
    assert depth.dtype == np.float32 and 0.3 < np.median(depth[depth > 0]) < 1.5  # metres
    for _, _, inst in lmo_instances(lmo_root):
        assert is_rotation(inst.T_cam_from_model[:3, :3], tol=0.01)  # as stored: LM-O drifts by 0.5%
        assert 0.3 < inst.T_cam_from_model[2, 3] < 1.6  # mm → m


def test_projected_3d_box_contains_bbox_obj(lmo_root: Path) -> None:
    """The 8 corners of models_info's box under the GT pose project around bop_toolkit's bbox_obj (±2 px)."""
    n = 0
    for ds, fr, inst in lmo_instances(lmo_root):
        if inst.gt_info.visib_fract <= 0:
            continue
        info = ds.models.info[inst.obj_id]
        uv = project(transform_points(inst.T_cam_from_model, box_corners(info.bbox_min_m, info.bbox_size_m)),
                     fr.camera.K)
        x, y, w, h = inst.gt_info.bbox_obj
        lo, hi = uv.min(0), uv.max(0)
        assert x >= lo[0] - 2 and y >= lo[1] - 2 and x + w <= hi[0] + 2 and y + h <= hi[1] + 2, (fr.key, inst)
        n += 1
    assert n >= 80


def test_rendered_silhouettes_match_bbox_obj(lmo_root: Path) -> None:
    """render_instance's full-silhouette boxes equal bop_toolkit's bbox_obj within 2 px for ≥ 99% of instances."""
    errs, count_ratio = [], []
    for ds, fr, inst in lmo_instances(lmo_root):
        m = ds.models.get(inst.obj_id)
        r = render_instance(transform_points(inst.T_cam_from_model, m.vertices_m), m.faces, fr.camera.K,
                            fr.camera.width, fr.camera.height)
        a, b = np.array(r.bbox_obj), np.array(inst.gt_info.bbox_obj)
        errs.append(np.abs(np.r_[a[:2], a[:2] + a[2:]] - np.r_[b[:2], b[:2] + b[2:]]).max())
        if inst.gt_info.px_count_all > 0:
            count_ratio.append(r.px_count_all / inst.gt_info.px_count_all)
    errs = np.array(errs)
    assert len(errs) >= 85
    assert np.mean(errs <= 2) >= 0.99, sorted(errs)[-5:]
    # Silhouette areas agree too (bop_toolkit rasterises with OpenGL, we ray-cast pixel centres).
    assert np.median(np.abs(np.array(count_ratio) - 1)) < 0.02
