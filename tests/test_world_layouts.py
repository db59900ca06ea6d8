"""Static layouts: grouping frames whose objects keep their relative poses, registration, one world frame each."""

from __future__ import annotations

import json
import shutil
from itertools import combinations

import numpy as np
import pytest

from bopask.errors import FrameSkipped
from bopask.geometry import invert_T
from bopask.io.bop import BopDataset, T_world_from_cam
from bopask.world.layouts import LayoutConfig, scene_layouts


@pytest.mark.slow
def test_synth_static_scene_is_one_layout_registered_like_the_truth(synth_root):
    ds = BopDataset(synth_root)
    for sid in ds.scene_ids("test"):
        (lay,) = scene_layouts(ds, "test", sid)
        assert lay.world_source == "depth"
        assert [v.im_id for v in lay.views] == ds.scene("test", sid).im_ids
        assert len(lay.objects) == len(lay.views[0].frame.instances)
        ref_true = T_world_from_cam(lay.views[0].frame.camera)
        for v in lay.views:
            T_true = T_world_from_cam(v.frame.camera)
            rel_est = invert_T(lay.views[0].T_world_from_cam) @ v.T_world_from_cam
            rel_true = invert_T(ref_true) @ T_true
            np.testing.assert_allclose(rel_est, rel_true, atol=2e-3)
            assert abs(v.T_world_from_cam[2, 3] - T_true[2, 3]) < 0.005  # camera height
            assert v.T_world_from_cam[2, :3] @ T_true[2, :3] > np.cos(np.radians(0.5))
            # Every object of the view maps to an instance of that frame with the same obj_id.
            for oi, gi in v.gt_idx_of.items():
                assert v.frame.instances[gi].obj_id == lay.objects[oi].obj_id
        assert lay.scene_points_world is not None
        # The fused cloud's table lies at z = 0: its densest height band is within 5 mm of it.
        z = lay.scene_points_world[:, 2]
        hist, edges = np.histogram(z, bins=np.arange(-0.05, 0.3, 0.005))
        k = np.argmax(hist)
        assert abs((edges[k] + edges[k + 1]) / 2) <= 0.005  # the densest band's centre
        # Objects rest on the table.
        for o in lay.objects:
            assert abs(o.aabb_world()[0][2]) < 0.01


def test_given_world_is_used_when_asked(synth_root):
    ds = BopDataset(synth_root)
    (lay,) = scene_layouts(ds, "test", 0, LayoutConfig(use_given_world=True))
    assert lay.world_source == "given"
    for v in lay.views:
        np.testing.assert_allclose(v.T_world_from_cam, T_world_from_cam(v.frame.camera), atol=1e-9)


def _centres(fr, ds) -> dict[int, np.ndarray]:
    """Object centres [m] in the camera frame by obj_id (LM-O has one instance per object)."""
    return {i.obj_id: (i.T_cam_from_model @ np.r_[ds.models.info[i.obj_id].bbox_min_m
                                                  + ds.models.info[i.obj_id].bbox_size_m / 2, 1])[:3]
            for i in fr.instances}


def _pair_dists(c: dict[int, np.ndarray]) -> dict[tuple[int, int], float]:
    return {(a, b): float(np.linalg.norm(c[a] - c[b])) for a, b in combinations(sorted(c), 2)}


def test_lmo_layouts_split_where_objects_move(lmo_root):
    ds = BopDataset(lmo_root)
    frames = [3, 58, 791, 982]
    skipped: list[FrameSkipped] = []
    lays = scene_layouts(ds, "test", 2, frames=frames, skipped=skipped)
    assert not skipped
    assert sorted(im for lay in lays for im in lay.frames) == frames
    sc = ds.scene("test", 2)
    dists = {im: _pair_dists(_centres(sc.frame(im), ds)) for im in frames}
    for lay in lays:
        ims = lay.frames
        for a, b in combinations(ims, 2):  # inside a layout, inter-object distances are kept
            common = dists[a].keys() & dists[b].keys()
            assert max(abs(dists[a][k] - dists[b][k]) for k in common) < 0.03
        assert lay.world_source == ("depth" if 3 in ims else "models")
    for la, lb in combinations(lays, 2):  # across layouts, something moved
        a, b = la.frames[0], lb.frames[0]
        common = dists[a].keys() & dists[b].keys()
        assert max(abs(dists[a][k] - dists[b][k]) for k in common) > 0.01
    lay3 = next(lay for lay in lays if 3 in lay.frames)
    assert lay3.depth_frames == [3] and lay3.scene_points_world is not None
    for o in lay3.objects:
        assert -0.02 <= o.aabb_world()[0][2] <= 0.02


def test_frames_without_models_are_skipped(synth_root, tmp_path):
    root = tmp_path / "ds"
    (root / "models").mkdir(parents=True)
    info = json.loads((synth_root / "models" / "models_info.json").read_text())
    used = {g["obj_id"] for gts in json.loads((synth_root / "test" / "000000" / "scene_gt.json").read_text()).values()
            for g in gts}
    keep = {k: v for k, v in info.items() if int(k) not in used}
    (root / "models" / "models_info.json").write_text(json.dumps(keep or {"999": next(iter(info.values()))}))
    (root / "test").symlink_to(synth_root / "test")
    skipped: list[FrameSkipped] = []
    assert scene_layouts(BopDataset(root), "test", 0, skipped=skipped) == []
    assert len(skipped) == 3 and all("model" in e.message for e in skipped)


@pytest.mark.slow
def test_instances_without_a_mesh_file_are_left_out(synth_root, tmp_path):
    root = tmp_path / "ds"
    (root / "models").mkdir(parents=True)
    shutil.copy(synth_root / "models" / "models_info.json", root / "models" / "models_info.json")
    gts = json.loads((synth_root / "test" / "000000" / "scene_gt.json").read_text())
    used = sorted({g["obj_id"] for v in gts.values() for g in v})
    lost = used[0]
    for oid in used[1:]:
        (root / "models" / f"obj_{oid:06d}.ply").symlink_to(synth_root / "models" / f"obj_{oid:06d}.ply")
    (root / "test").symlink_to(synth_root / "test")
    (lay,) = scene_layouts(BopDataset(root), "test", 0)
    assert lost not in {o.obj_id for o in lay.objects}
    assert all(lost in m for m in lay.missing_models.values()) and lay.missing_models
