"""Grasps on synthetic BOP frames and on capture folders made from them (single view, no meshes), checked
against the meshes; the `grasps` command."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image

from bopask.geometry import invert_T, transform_points
from bopask.grasp.api import GraspConfig, object_grasps
from bopask.grasp.gripper import keypoints_2d
from bopask.io.bop import BopDataset
from helpers_grasp import GRIPPER, Truth, assert_rates, check, summarise
from helpers_layout import layout_from_frame

pytestmark = pytest.mark.slow


def synth_frames(root: Path, n: int = 2):
    ds = BopDataset(root)
    frames = [fr for sid in ds.scene_ids("test") for fr in ds.scene("test", sid).frames()]
    return ds, frames[:: max(1, len(frames) // n)][:n]


def test_synth_bop_frames(synth_root: Path) -> None:
    ds, frames = synth_frames(synth_root)
    total = {"n": 0, "contacts": 0, "force_closure": 0, "object_free": 0, "table_free": 0}
    missing = []
    for fr in frames:
        lay = layout_from_frame(fr, ds.models, invert_T(fr.camera.T_cam_from_world))
        truth = Truth([trimesh.Trimesh(transform_points(o.T_world_from_model, o.model.vertices_m), o.model.faces,
                                       process=False) for o in lay.objects])
        t, m = summarise(lay, truth, GraspConfig())
        total = {k: total[k] + t[k] for k in total}
        missing += m
    print("synth BOP:", total, "fitting objects without a grasp:", missing)
    assert_rates(total)
    assert missing == []


def write_capture(fr, out: Path) -> Path:
    """A SPEC capture folder from a synthetic BOP frame: rgb, depth (mm), instance mask from mask_visib."""
    out.mkdir(parents=True, exist_ok=True)
    Image.open(fr.rgb_path).save(out / "rgb.png")
    Image.open(fr.depth_path).save(out / "depth.png")
    mask = np.zeros((fr.camera.height, fr.camera.width), np.uint8)
    for inst in fr.instances:
        m = fr.mask(inst.gt_idx, visible=True)
        if m is not None:
            mask[m] = inst.gt_idx + 1
    Image.fromarray(mask).save(out / "mask.png")
    (out / "camera.json").write_text(json.dumps({"cam_K": fr.camera.K.ravel().tolist(),
                                                 "depth_scale": fr.camera.depth_scale}))
    return out


def test_synth_captures_single_view(synth_root: Path, tmp_path: Path) -> None:
    from bopask.io.capture import load_capture
    from bopask.world.capture import capture_layout

    ds, frames = synth_frames(synth_root)
    total = {"n": 0, "contacts": 0, "force_closure": 0, "object_free": 0, "table_free": 0}
    for k, fr in enumerate(frames):
        lay = capture_layout(load_capture(write_capture(fr, tmp_path / f"cap{k}")))
        T_wc = lay.views[0].T_world_from_cam
        by_id = {inst.gt_idx + 1: inst for inst in fr.instances}
        meshes = []
        for o in lay.objects:
            inst = by_id[o.obj_id]
            mdl = ds.models.get(inst.obj_id)
            meshes.append(trimesh.Trimesh(transform_points(T_wc @ inst.T_cam_from_model, mdl.vertices_m), mdl.faces,
                                          process=False))
        truth = Truth(meshes)
        for i in range(len(lay.objects)):
            t = check(truth, i, object_grasps(lay, i), table_z=-0.002)
            total = {q: total[q] + t[q] for q in total}
    print("synth captures:", total)
    # One view: a hidden contact must lie on a fitted axis of revolution or on a wall the top face pins
    # down, and a guessed neighbour's camera shadow counts as occupied (measured: 32/33, 33/33, 32/33).
    assert_rates(total, 0.95, 0.95)


def test_grasps_command_json(synth_root: Path, tmp_path: Path) -> None:
    _, frames = synth_frames(synth_root, 1)
    cap = write_capture(frames[0], tmp_path / "cap")
    ids = [int(i) for i in np.unique(np.asarray(Image.open(cap / "mask.png"))) if i]
    r = subprocess.run([sys.executable, "-m", "bopask.cli", "grasps", str(cap), "--object", str(ids[0]), "--top", "3",
                        "--json"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert set(res["gripper"]) == {"max_width_m", "finger_length_m", "finger_thickness_m", "palm_depth_m"}
    assert [o["id"] for o in res["objects"]] == [ids[0]]
    gs = res["objects"][0]["grasps"]
    assert 1 <= len(gs) <= 3
    K = np.array(json.loads((cap / "camera.json").read_text())["cam_K"]).reshape(3, 3)
    for g in gs:
        T = np.array(g["T_cam_from_grasp"])
        assert keypoints_2d(T, g["width_m"], K, GRIPPER) == g["points_2d"]
        c = np.array(g["contacts_cam"])
        assert np.allclose(np.linalg.norm(c[1] - c[0]), g["width_m"], atol=0.01)
    bad = subprocess.run([sys.executable, "-m", "bopask.cli", "grasps", str(cap), "--object", "99", "--json"],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "have" in bad.stderr and bad.stdout == ""
