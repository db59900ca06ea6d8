"""`generate` on the real LM-O sample: every frame gets pose, spatial and depth questions, checked
against BOP's own annotations (scene_gt, scene_gt_info bbox_obj); the manifest says what was skipped."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from bopask.qa.config import GenerateConfig
from bopask.qa.generate import generate

FRAMES = [3, 58, 136, 258, 402, 499, 611, 737, 791, 883, 982, 1131]


@pytest.fixture(scope="module")
def lmo_out(lmo_root: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("lmo") / "out"
    generate(GenerateConfig(root=lmo_root, out=out, progress=False, types=("pose", "spatial", "depth")))
    return out


def recs(out: Path, t: str) -> list[dict]:
    return [json.loads(x) for p in sorted((out / "qa").glob(f"{t}-*.jsonl")) for x in p.read_text().splitlines()]


def test_every_frame_has_pose_spatial_depth(lmo_out: Path, schema_path: Path) -> None:
    v = jsonschema.Draft202012Validator(json.loads(schema_path.read_text()))
    for t in ("pose", "spatial", "depth"):
        rs = recs(lmo_out, t)
        for r in rs:
            v.validate(r)
        assert sorted({r["im_id"] for r in rs}) == FRAMES, t


def test_pose_against_bop_annotations(lmo_out: Path, lmo_root: Path) -> None:
    d = lmo_root / "test" / "000002"
    cam = json.loads((d / "scene_camera.json").read_text())
    gt = json.loads((d / "scene_gt.json").read_text())
    info = json.loads((d / "scene_gt_info.json").read_text())
    for r in recs(lmo_out, "pose"):
        g = gt[str(r["im_id"])][r["target"]["gt_idx"]]
        gi = info[str(r["im_id"])][r["target"]["gt_idx"]]
        assert gi["visib_fract"] >= 0.3 and g["obj_id"] == r["target"]["obj_id"]
        K = np.reshape(cam[str(r["im_id"])]["cam_K"], (3, 3))
        pc = np.array(r["target"]["corners_cam"]) * 1000
        R, t = np.reshape(g["cam_R_m2c"], (3, 3)), np.asarray(g["cam_t_m2c"])
        corners_model = (pc - t) @ R  # back to the model frame: must be the models_info box
        lo, hi = corners_model.min(0), corners_model.max(0)
        mi = json.loads((lmo_root / "models" / "models_info.json").read_text())[str(g["obj_id"])]
        # LM-O's stored rotations are ~0.5% off orthonormal (the reader re-orthonormalises): 1% slack.
        assert np.allclose(lo, [mi["min_x"], mi["min_y"], mi["min_z"]], rtol=0.01, atol=0.5)
        assert np.allclose(hi - lo, [mi["size_x"], mi["size_y"], mi["size_z"]], rtol=0.01, atol=0.5)
        uv = np.array(r["target"]["corners_2d"])
        # The model's projected vertices (BOP's bbox_obj) lie inside the projected box.
        x, y, w, h = gi["bbox_obj"]
        assert uv[:, 0].min() <= x + 2 and uv[:, 1].min() <= y + 2
        assert uv[:, 0].max() >= x + w - 2 and uv[:, 1].max() >= y + h - 2
        assert np.allclose(uv, (pc[:, :2] / pc[:, 2:]) * K[[0, 1], [0, 1]] + K[:2, 2], atol=1e-6)


def test_yes_no_balanced_per_relation_in_every_frame(lmo_out: Path) -> None:
    """Every relation is asked as often yes as no in each frame, within one (LM-O's pairs allow exactly)."""
    gap: dict[tuple[int, str], int] = {}
    for r in recs(lmo_out, "spatial") + recs(lmo_out, "depth"):
        key = (r["im_id"], r["target"]["relation"])
        gap[key] = gap.get(key, 0) + (1 if r["target"]["label"] else -1)
    assert all(abs(g) <= 1 for g in gap.values()), gap
    per_rel: dict[str, int] = {}
    for (_, rel), g in gap.items():
        per_rel[rel] = per_rel.get(rel, 0) + g
    assert set(per_rel) >= {"left_of", "right_of", "in_front_of", "behind", "farther", "closer"}, per_rel
    assert all(abs(g) <= 2 for g in per_rel.values()), per_rel


def test_depth_labels_against_gt_translations(lmo_out: Path, lmo_root: Path) -> None:
    from bopask.io.bop import BopDataset

    ds = BopDataset(lmo_root)
    sc = ds.scene("test", 2)
    n = 0
    for r in recs(lmo_out, "depth"):
        fr = sc.frame(r["im_id"])

        def dist(inst: dict, fr=fr) -> float:
            i = fr.instances[inst["gt_idx"]]
            v = ds.models.get(i.obj_id).vertices_m @ i.T_cam_from_model[:3, :3].T + i.T_cam_from_model[:3, 3]
            return float(np.linalg.norm((v.min(0) + v.max(0)) / 2))  # AABB centre: rotation-invariant frame
        da, db = dist(r["target"]["a"]), dist(r["target"]["b"])
        farther = da > db
        assert farther == (r["target"]["label"] == (r["target"]["relation"] == "farther")), r["id"]
        n += 1
    assert n >= 12


@pytest.mark.slow
def test_all_types_on_the_depth_frame_and_skips_reported(lmo_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "o"
    res = subprocess.run([sys.executable, "-m", "bopask.cli", "generate", str(lmo_root), "--split", "test",
                          "--frames", "3,58,99999", "--out", str(out), "--json", "--no-progress"],
                         capture_output=True, text=True, timeout=500)
    assert res.returncode == 0, res.stderr[-2000:]
    m = json.loads(res.stdout)
    assert m["counts"]["pose"] > 0 and m["counts"]["grasp"] > 0 and m["counts"]["trajectory"] > 0
    assert {"scene_id": 2, "im_id": 99999, "reason": "not in the scene"} in m["skipped"]["frames"]
    assert all({"type", "reason", "count", "frames"} <= set(q) for q in m["skipped"]["questions"])
    bad = subprocess.run([sys.executable, "-m", "bopask.cli", "generate", str(lmo_root), "--scenes", "7",
                          "--out", str(tmp_path / "x")], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "scene 7" in bad.stderr and bad.stderr.count("\n") == 1


def test_invisible_instances_never_asked_and_pose_rule(lmo_out: Path, lmo_root: Path) -> None:
    """No record names an instance with bbox_obj = [-1, ...] or visib_fract < 0.3 (BOP's scene_gt_info);
    a pose is asked exactly when its 8 box corners all project inside the image (all 8 objects fit
    max_pose, so every eligible instance is asked)."""
    d = lmo_root / "test" / "000002"
    info = json.loads((d / "scene_gt_info.json").read_text())
    gt = json.loads((d / "scene_gt.json").read_text())
    cam = json.loads((d / "scene_camera.json").read_text())
    mi = json.loads((lmo_root / "models" / "models_info.json").read_text())
    hidden = {(int(im), k) for im, rows in info.items() for k, g in enumerate(rows)
              if g["bbox_obj"][2] < 0 or g["visib_fract"] < 0.3}
    assert (258, 3) in hidden  # 2.7% visible in this sample (no out-of-frame instance among its 12 frames)
    for t in ("pose", "spatial", "depth"):
        for r in recs(lmo_out, t):
            tg = r["target"]
            for inst in ([tg] if t == "pose" else [tg["a"], tg["b"]]):
                assert (r["im_id"], inst["gt_idx"]) not in hidden, r["id"]
    asked = {(r["im_id"], r["target"]["gt_idx"]) for r in recs(lmo_out, "pose")}
    for r in recs(lmo_out, "pose"):
        assert np.all((np.array(r["target"]["corners_2d"]) >= 0) & (np.array(r["target"]["corners_2d"]) <= [640, 480]))
    for im in FRAMES:
        K = np.reshape(cam[str(im)]["cam_K"], (3, 3))
        for k, g in enumerate(gt[str(im)]):
            if (im, k) in hidden:
                continue
            m = mi[str(g["obj_id"])]
            lo = np.array([m["min_x"], m["min_y"], m["min_z"]])
            c = lo + np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)]) * [m["size_x"], m["size_y"], m["size_z"]]
            p = c @ np.reshape(g["cam_R_m2c"], (3, 3)).T + g["cam_t_m2c"]
            uv = p[:, :2] / p[:, 2:] * K[[0, 1], [0, 1]] + K[:2, 2]
            margin = np.min(np.r_[uv.ravel(), 640 - uv[:, 0], 480 - uv[:, 1]])
            if margin > 3:  # clearly inside (the symmetric egg box and glue are relabelled, not moved)
                assert (im, k) in asked, (im, k, g["obj_id"])
            elif margin < -3:
                assert (im, k) not in asked, (im, k, g["obj_id"])


def test_visibility_rendered_when_scene_gt_info_is_absent(lmo_root: Path, tmp_path: Path) -> None:
    """Without scene_gt_info.json (and without masks, as here) visib_fract comes from rendered masks of the
    annotated objects: it agrees with BOP's (or exceeds it where an unannotated object occludes), and a barely visible instance is not asked about."""
    from bopask.io.bop import BopDataset
    from bopask.qa.facts import view_facts
    from bopask.relations.spatial import RelationConfig
    from bopask.world.layouts import scene_layouts

    root = tmp_path / "lmo"
    (root / "test" / "000002").mkdir(parents=True)
    (root / "models").symlink_to(lmo_root / "models")
    for name in ("scene_camera.json", "scene_gt.json", "rgb", "depth"):
        (root / "test" / "000002" / name).symlink_to(lmo_root / "test" / "000002" / name)
    info = json.loads((lmo_root / "test" / "000002" / "scene_gt_info.json").read_text())
    ds = BopDataset(root)
    frames = [3, 58, 258, 982]
    diffs = []
    for lay in scene_layouts(ds, "test", 2, GenerateConfig().layout_config(), frames=frames):
        for view in lay.views:
            f = view_facts(lay, view, ds.models, RelationConfig())
            truth = np.array([info[str(view.im_id)][int(g)]["visib_fract"] for g in f.gt_idx])
            diffs += list(f.visib - truth)
            out_of_frame = np.array([info[str(view.im_id)][int(g)]["bbox_obj"][2] < 0 for g in f.gt_idx])
            assert np.all(f.visib[out_of_frame] == 0) and not np.any(f.askable[out_of_frame])
            assert not np.any(f.askable & (truth < 0.1))
    diffs = np.array(diffs)
    # Rendering sees only the annotated objects: it misses occluders BOP's depth test sees (never the reverse).
    assert len(diffs) >= 20 and np.median(np.abs(diffs)) < 0.05 and diffs.min() > -0.05, np.round(diffs, 2)
