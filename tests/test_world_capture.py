"""`bopask world` on a capture folder and on a BOP scene; capture_layout's observed objects."""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest
from typer.testing import CliRunner

from bopask.cli import app
from bopask.geometry import transform_points
from bopask.io.bop import BopDataset, T_world_from_cam
from bopask.io.capture import load_capture
from bopask.io.images import write_png
from bopask.world.capture import capture_layout
from helpers_cli import BOPASK

pytestmark = pytest.mark.slow

SPEC_KEYS = {"T_world_from_cam", "table_normal_cam", "camera_height_m", "inliers"}


@pytest.fixture(scope="module")
def capture_dir(synth_noisy_root, tmp_path_factory):
    """A capture folder made from synth scene 0 frame 0: rgb, depth (mm), instance mask (gt_idx + 1), labels."""
    fr = BopDataset(synth_noisy_root).scene("test", 0).frame(0)
    out = tmp_path_factory.mktemp("capture")
    shutil.copy(fr.rgb_path, out / "rgb.png")
    shutil.copy(fr.depth_path, out / "depth.png")
    (out / "camera.json").write_text(json.dumps({"cam_K": fr.camera.K.ravel().tolist(),
                                                 "depth_scale": fr.camera.depth_scale}))
    ids = np.zeros((fr.camera.height, fr.camera.width), np.uint8)
    for inst in fr.instances:
        ids[fr.mask(inst.gt_idx, visible=True) & (ids == 0)] = inst.gt_idx + 1
    write_png(out / "mask.png", ids)
    (out / "labels.json").write_text(json.dumps({"1": "the first object"}))
    return out, fr


def test_world_json_of_a_capture_has_spec_keys_and_truth(capture_dir):
    folder, fr = capture_dir
    res = CliRunner().invoke(app, ["world", str(folder), "--json"])
    assert res.exit_code == 0, res.output
    js = json.loads(res.stdout)
    assert SPEC_KEYS <= set(js)
    T_true = T_world_from_cam(fr.camera)
    n = np.array(js["table_normal_cam"])
    assert np.degrees(np.arccos(np.clip(n @ T_true[2, :3], -1, 1))) < 0.5
    assert abs(js["camera_height_m"] - T_true[2, 3]) < 0.005
    np.testing.assert_allclose(np.array(js["T_world_from_cam"])[2, :3], n, atol=1e-9)


def test_capture_layout_objects_sit_on_the_table_where_gt_puts_them(capture_dir):
    folder, fr = capture_dir
    lay = capture_layout(load_capture(folder))
    assert len(lay.objects) == len(fr.instances)
    assert lay.objects[0].label == "the first object"
    T_wc = lay.views[0].T_world_from_cam
    for o in lay.objects:
        inst = fr.instances[o.obj_id - 1]
        assert o.gt_idx == 0 and np.allclose(o.T_world_from_model, np.eye(4))
        assert o.points_world.shape == o.normals_world.shape
        assert o.points_world[:, 2].min() > -0.01  # nothing under the table
        # Observed points lie near the GT model's position (its centre in the world, from the GT pose).
        c_true = transform_points(T_wc @ inst.T_cam_from_model, np.zeros((1, 3)))[0]
        assert np.linalg.norm(np.median(o.points_world, 0)[:2] - c_true[:2]) < 0.1
        # Normals point to the camera's side.
        cam = T_wc[:3, 3]
        assert np.mean(np.einsum("ij,ij->i", o.normals_world, cam - o.points_world) > 0) > 0.99
    assert lay.scene_points_world is not None and len(lay.scene_points_world) > 1000


def test_capture_without_mask_segments_its_objects(capture_dir, tmp_path):
    """Without mask.png the objects are segmented above the table: each GT instance (visible mask) is found
    with mask IoU ≥ 0.5, and the world frame is the table's."""
    folder, fr = capture_dir
    for f in ("rgb.png", "depth.png", "camera.json"):
        shutil.copy(folder / f, tmp_path / f)
    lay = capture_layout(load_capture(tmp_path))
    assert lay.capture.mask_source == "segmented"
    seg = lay.capture.instance_mask
    truth = load_capture(folder).instance_mask
    ious = [max(((truth == i) & (seg == j)).sum() / ((truth == i) | (seg == j)).sum()
                for j in np.unique(seg) if j) for i in np.unique(truth) if i]
    print("synthetic capture IoU", np.round(ious, 2).tolist())
    assert np.mean(np.array(ious) >= 0.5) >= 0.8
    assert len(lay.objects) == int(seg.max())
    assert abs(lay.views[0].T_world_from_cam[2, 3] - T_world_from_cam(fr.camera)[2, 3]) < 0.005


def test_world_command_on_a_bop_frame(synth_root):
    res = CliRunner().invoke(app, ["world", str(synth_root), "--split", "test", "--scene", "0", "--frame", "1",
                                   "--json"])
    assert res.exit_code == 0, res.output
    js = json.loads(res.stdout)
    assert SPEC_KEYS <= set(js) and len(js["layouts"]) == 1
    T_true = T_world_from_cam(BopDataset(synth_root).scene("test", 0).frame(1).camera)
    assert abs(js["camera_height_m"] - T_true[2, 3]) < 0.005


def test_world_command_bad_input_exits_2(tmp_path):
    res = subprocess.run([*BOPASK, "world", str(tmp_path), "--json"], capture_output=True, text=True)
    assert res.returncode == 2 and res.stdout == ""
    assert len(res.stderr.strip().splitlines()) == 1 and str(tmp_path) in res.stderr
