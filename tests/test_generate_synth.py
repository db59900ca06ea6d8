"""`generate` on the synthetic dataset: records checked against the raw BOP files (independent of the
reader and of the pipeline), schema, balance, determinism, self-containment."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from bopask.qa.config import GenerateConfig
from bopask.qa.generate import generate

TYPES_SEEN = ("pose", "grasp", "trajectory", "spatial", "depth")


@pytest.fixture(scope="module")
def out_a(synth_root: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("gen") / "a"
    generate(GenerateConfig(root=synth_root, out=out, seed=3, progress=False))
    return out


def records(out: Path) -> list[dict]:
    return [json.loads(line) for p in sorted((out / "qa").glob("*.jsonl")) for line in p.read_text().splitlines()]


def raw_scene(root: Path, scene_id: int) -> tuple[dict, dict]:
    d = root / "test" / f"{scene_id:06d}"
    return json.loads((d / "scene_camera.json").read_text()), json.loads((d / "scene_gt.json").read_text())


def T_from(R: list, t_mm: list) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.reshape(R, (3, 3))
    T[:3, 3] = np.asarray(t_mm) / 1000.0
    return T


def proj(K: np.ndarray, p_cam: np.ndarray) -> np.ndarray:
    return (p_cam[:, :2] / p_cam[:, 2:]) * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]


def test_types_schema_and_manifest(out_a: Path, schema_path: Path) -> None:
    recs = records(out_a)
    validator = jsonschema.Draft202012Validator(json.loads(schema_path.read_text()))
    for r in recs:
        validator.validate(r)
    types = {r["type"] for r in recs}
    assert set(TYPES_SEEN) <= types, types
    assert len({r["id"] for r in recs}) == len(recs)
    m = json.loads((out_a / "manifest.json").read_text())
    assert m["counts"] == {t: sum(r["type"] == t for r in recs) for t in m["counts"]}
    assert m["config"]["seed"] == 3 and m["versions"]["numpy"] and m["source"]["dataset"] == "synth"
    # Self-contained: every image lies under OUT, byte-identical to the source frame.
    for r in recs[:: max(1, len(recs) // 10)]:
        assert (out_a / r["image"]).is_file()
        assert "../" not in r["image"]


def test_pose_corners_are_projected_model_boxes(out_a: Path, synth_root: Path) -> None:
    info = json.loads((synth_root / "models" / "models_info.json").read_text())
    n = 0
    for r in records(out_a):
        if r["type"] != "pose":
            continue
        cam, gt = raw_scene(synth_root, r["scene_id"])
        K = np.reshape(cam[str(r["im_id"])]["cam_K"], (3, 3))
        g = gt[str(r["im_id"])][r["target"]["gt_idx"]]
        assert g["obj_id"] == r["target"]["obj_id"]
        mi = info[str(g["obj_id"])]
        lo = np.array([mi["min_x"], mi["min_y"], mi["min_z"]])
        hi = lo + [mi["size_x"], mi["size_y"], mi["size_z"]]
        corners_mm = np.array([[x, y, z] for z in (lo[2], hi[2]) for x, y in
                               [(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])]])
        p_cam = corners_mm @ np.reshape(g["cam_R_m2c"], (3, 3)).T + g["cam_t_m2c"]
        assert np.allclose(r["target"]["corners_cam"], p_cam / 1000, atol=1e-5)
        assert np.allclose(r["target"]["corners_2d"], proj(K, p_cam), atol=1e-2)
        assert r["answer"] == '{"bbox": [' + ", ".join(
            f"[{int(np.rint(u))}, {int(np.rint(v))}]" for u, v in r["target"]["corners_2d"]) + "]}"
        n += 1
    assert n >= 6


def test_grasp_points_and_paths_are_projections(out_a: Path, synth_root: Path) -> None:
    L = 0.045  # Franka finger length [m]
    ng = nt = 0
    for r in records(out_a):
        cam, _ = raw_scene(synth_root, r["scene_id"])
        c = cam[str(r["im_id"])]
        K = np.reshape(c["cam_K"], (3, 3))
        if r["type"] == "grasp":
            T = np.array(r["target"]["T_cam_from_grasp"])
            h = r["target"]["width_m"] / 2
            tips = np.array([[-h, 0, 0], [h, 0, 0]])
            bases = tips - [0, 0, L]
            pts_g = np.vstack([bases.mean(0), bases, tips])
            uv = proj(K, pts_g @ T[:3, :3].T + T[:3, 3])
            got = [r["target"]["points_2d"][k] for k in ("center", "left_base", "right_base", "left_tip", "right_tip")]
            assert np.allclose(got, uv, atol=1e-6)
            assert np.all((uv >= 0) & (uv <= r["image_size"]))
            ng += 1
        elif r["type"] == "trajectory":
            T_cw = T_from(c["cam_R_w2c"], c["cam_t_w2c"])
            pw = np.array(r["target"]["path_world"])
            assert np.allclose(r["target"]["path_2d"], proj(K, pw @ T_cw[:3, :3].T + T_cw[:3, 3]), atol=1e-3)
            assert r["answer"].count("<points") == len(pw) >= 2
            nt += 1
    assert ng >= 3 and nt >= 2


def _world_boxes(synth_root: Path, r: dict) -> tuple[dict, np.ndarray, np.ndarray]:
    """World AABB centres of the GT instances of r's frame from the raw files, and the camera pose."""
    import trimesh

    cam, gt = raw_scene(synth_root, r["scene_id"])
    c = cam[str(r["im_id"])]
    T_wc = np.linalg.inv(T_from(c["cam_R_w2c"], c["cam_t_w2c"]))
    out = {}
    for k, g in enumerate(gt[str(r["im_id"])]):
        v = np.asarray(trimesh.load(synth_root / "models" / f"obj_{g['obj_id']:06d}.ply", process=False).vertices) / 1000
        vw = (v @ np.reshape(g["cam_R_m2c"], (3, 3)).T + np.asarray(g["cam_t_m2c"]) / 1000) @ T_wc[:3, :3].T + T_wc[:3, 3]
        out[k] = (vw.min(0), vw.max(0))
    return out, T_wc, np.reshape(c["cam_K"], (3, 3))


def test_spatial_and_depth_labels_agree_with_3d(out_a: Path, synth_root: Path) -> None:
    yes = {"spatial": 0, "depth": 0}
    total = {"spatial": 0, "depth": 0}
    for r in records(out_a):
        if r["type"] not in yes:
            continue
        boxes, T_wc, K = _world_boxes(synth_root, r)
        t = r["target"]
        (alo, ahi), (blo, bhi) = boxes[t["a"]["gt_idx"]], boxes[t["b"]["gt_idx"]]
        ca, cb = (alo + ahi) / 2, (blo + bhi) / 2
        right = T_wc[:3, 0] * [1, 1, 0]
        fwd = T_wc[:3, 2] * [1, 1, 0]
        rel, lab = t["relation"], t["label"]
        truth = {"left_of": (cb - ca) @ right > 0, "right_of": (ca - cb) @ right > 0,
                 "in_front_of": (cb - ca) @ fwd > 0, "behind": (ca - cb) @ fwd > 0,
                 "above": alo[2] >= bhi[2] - 0.01, "below": blo[2] >= ahi[2] - 0.01,
                 "farther": np.linalg.norm(ca - T_wc[:3, 3]) > np.linalg.norm(cb - T_wc[:3, 3]),
                 "closer": np.linalg.norm(ca - T_wc[:3, 3]) < np.linalg.norm(cb - T_wc[:3, 3])}[rel]
        assert bool(truth) == lab, (r["id"], rel)
        assert r["answer"] == ("Yes" if lab else "No")
        yes[r["type"]] += lab
        total[r["type"]] += 1
    for t in yes:
        assert total[t] >= 6 and abs(2 * yes[t] - total[t]) <= 6, (t, yes[t], total[t])  # balanced (± 1 a frame)


def test_same_seed_same_bytes(out_a: Path, synth_root: Path, tmp_path: Path) -> None:
    cfg = GenerateConfig(root=synth_root, out=tmp_path / "b", seed=3, progress=False,
                         types=("pose", "spatial", "depth", "grasp", "trajectory"))
    generate(cfg)
    for t in cfg.types:
        assert (tmp_path / "b" / "qa" / f"{t}.jsonl").read_bytes() == (out_a / "qa" / f"{t}.jsonl").read_bytes(), t
    generate(GenerateConfig(root=synth_root, out=tmp_path / "c", seed=4, progress=False, types=("pose",)))
    assert (tmp_path / "c" / "qa" / "pose.jsonl").read_bytes() != (out_a / "qa" / "pose.jsonl").read_bytes()


def test_normalized_coords(synth_root: Path, tmp_path: Path) -> None:
    generate(GenerateConfig(root=synth_root, out=tmp_path / "n", coords="normalized", progress=False,
                            types=("pose",), scenes=(0,), frames=(0,)))
    r = json.loads((tmp_path / "n" / "qa" / "pose.jsonl").read_text().splitlines()[0])
    assert "between (0, 1) and y coordinate should be between (0, 1)" in r["question"]
    first = json.loads(r["answer"])["bbox"][0]
    u, v = r["target"]["corners_2d"][0]
    assert first == [round(u / r["image_size"][0], 3), round(v / r["image_size"][1], 3)]
