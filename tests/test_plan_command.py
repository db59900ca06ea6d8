"""`bopask plan`: SPEC's JSON keys, frames consistent with each other, bad input as exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from bopask.errors import InputError
from bopask.geometry import invert_T, project, transform_points
from bopask.io.bop import BopDataset
from bopask.plan.run import PlanCommandConfig, plan_command


def _frame(root):
    ds = BopDataset(root)
    split = ds.splits()[0]
    sid = ds.scene_ids(split)[0]
    return ds, split, sid, ds.scene(split, sid).frames()[0]


@pytest.mark.slow
def test_bop_frame_plan_by_gt_index(synth_root):
    ds, split, sid, fr = _frame(synth_root)
    res = plan_command(PlanCommandConfig(synth_root, from_gt=0, to_gt=1, split=split, scene=sid, frame=fr.im_id))
    assert res["found"] and res["from"]["gt_idx"] == 0 and res["to"]["gt_idx"] == 1
    T_wc = np.array(res["T_world_from_cam"])
    pw, pc, uv = (np.array(res[k]) for k in ("path_world", "path_cam", "path_2d"))
    assert pw.shape[1] == 3 and pc.shape == pw.shape and uv.shape == (len(pw), 2)
    assert np.allclose(transform_points(invert_T(T_wc), pw), pc, atol=1e-9)
    assert np.allclose(project(pc, fr.camera.K), uv, atol=1e-6)
    # The start projects near the source object's image: within its bbox_obj grown by 40 px (it is above it).
    x, y, w, h = fr.instances[0].gt_info.bbox_obj
    assert x - 40 <= uv[0, 0] <= x + w + 40 and y - 80 <= uv[0, 1] <= y + h + 40


@pytest.mark.slow
def test_cli_json_is_one_object_and_bad_ids_exit_2(synth_root):
    _, split, sid, fr = _frame(synth_root)
    ids = [i.obj_id for i in fr.instances]
    base = [sys.executable, "-m", "bopask.cli", "plan", str(synth_root), "--split", split, "--scene", str(sid),
            "--frame", str(fr.im_id)]
    unique = [i for i in ids if ids.count(i) == 1]
    r = subprocess.run(base + ["--from", str(unique[0]), "--to", str(unique[1]), "--json"], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert {"T_world_from_cam", "path_world", "path_cam", "path_2d"} <= set(out)
    bad = subprocess.run(base + ["--from", "999", "--to", str(unique[1]), "--json"], capture_output=True, text=True,
                         timeout=120)
    assert bad.returncode == 2 and bad.stdout == "" and "999" in bad.stderr and len(bad.stderr.splitlines()) == 1


def test_missing_frame_options_are_input_errors(synth_root):
    with pytest.raises(InputError, match="--split"):
        plan_command(PlanCommandConfig(synth_root, from_id=1, to_id=2))


@pytest.mark.slow
def test_capture_plan_avoids_the_true_meshes(synth_root, tmp_path):
    """A synthetic frame written as a capture folder: the planner sees only depth, mask and K; every ordered
    pair's path is checked against the frame's GT meshes in the camera frame (2 cm beyond 5 cm of the ends)."""
    pytest.importorskip("bopask.world.capture", reason="capture_layout not written yet")
    import shutil

    import trimesh

    from bopask.io.images import write_png

    ds, split, sid, fr = _frame(synth_root)
    cap = tmp_path / "cap"
    cap.mkdir()
    K = fr.camera.K
    (cap / "camera.json").write_text(json.dumps({"cam_K": K.ravel().tolist(), "depth_scale": fr.camera.depth_scale}))
    shutil.copy(fr.rgb_path, cap / "rgb.png")
    shutil.copy(fr.depth_path, cap / "depth.png")
    mask = np.zeros((fr.camera.height, fr.camera.width), np.uint8)
    for inst in fr.instances:
        mask[fr.mask(inst.gt_idx, visible=True) > 0] = inst.gt_idx + 1
    write_png(cap / "mask.png", mask)
    from bopask.io.capture import load_capture
    from bopask.plan.collision import sample_segments
    from bopask.world.capture import capture_layout
    from helpers_plan import plan_all_pairs

    lay = capture_layout(load_capture(cap))
    T_cam_from_world = invert_T(lay.views[0].T_world_from_cam)
    a, b = lay.objects[0].obj_id, lay.objects[1].obj_id
    res = plan_command(PlanCommandConfig(cap, from_id=a, to_id=b))
    assert res["found"] and np.allclose(res["T_world_from_cam"], lay.views[0].T_world_from_cam)
    true_mesh = {}
    for inst in fr.instances:
        m = ds.models.get(inst.obj_id)
        true_mesh[inst.gt_idx + 1] = trimesh.Trimesh(transform_points(inst.T_cam_from_model, m.vertices_m), m.faces,
                                                     process=False)
    paths = plan_all_pairs(lay, seed=0)
    assert all(p is not None for p in paths.values())
    worst = np.inf
    for (i, j), p in paths.items():
        pc = transform_points(T_cam_from_world, p)
        pts = sample_segments(pc[:-1], pc[1:], 0.003)[0]
        pts = pts[(np.linalg.norm(pts - pc[0], axis=1) > 0.05) & (np.linalg.norm(pts - pc[-1], axis=1) > 0.05)]
        for iid, mesh in true_mesh.items():
            if iid in (lay.objects[i].obj_id, lay.objects[j].obj_id):
                continue
            lo, hi = mesh.bounds
            q = pts[np.all((pts > lo - 0.02) & (pts < hi + 0.02), axis=1)]  # farther from the box: farther from the mesh
            if len(q):
                tri = mesh.triangles
                cp = trimesh.triangles.closest_point(np.tile(tri, (len(q), 1, 1)), np.repeat(q, len(tri), 0))
                d = np.linalg.norm(cp - np.repeat(q, len(tri), 0), axis=1).reshape(len(q), len(tri)).min()
                worst = min(worst, d)
    assert worst >= 0.02, worst
