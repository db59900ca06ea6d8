"""A model's answers executed in MuJoCo on the scene each question was asked on: the ground-truth answers,
lifted from their 2D points alone, come back as the planned grasps and paths (same world frame) and
succeed; answers shifted 40 px fail more often; verification keeps only labels that execute."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

pytest.importorskip("mujoco")

SHIFT_PX = 40.0


def _records(out) -> list[dict]:
    return [r for t in ("grasp", "trajectory") for r in _records_of(out, t)]


@pytest.fixture(scope="module")
def oracle_dataset(synth_root, tmp_path_factory):
    """Grasp and trajectory records of the first frame of each synthetic scene, with oracle predictions."""
    from bopask.predict.baseline import baseline_predictions
    from bopask.qa.config import GenerateConfig
    from bopask.qa.generate import generate

    out = tmp_path_factory.mktemp("qa_sim") / "qa"
    generate(GenerateConfig(root=synth_root, out=out, frames=(0,), types=("grasp", "trajectory"), progress=False))
    records = _records(out)
    preds = out / "oracle.jsonl"
    preds.write_text("".join(json.dumps(p) + "\n" for p in baseline_predictions(records, "oracle")))
    return out, preds, records


def _lift_errors(out) -> np.ndarray:
    """(N, 2): position error [mm] and the larger of the approach and closing-axis angle errors [deg] of
    each grasp record's lifted answer against its planned grasp, both in the record's world frame."""
    from bopask.answers.dialects import detect_dialect
    from bopask.answers.parse import parse_grasp
    from bopask.grasp.gripper import FRANKA_HAND
    from bopask.grasp.lift import lift_grasp_on_object
    from bopask.io.bop import BopDataset
    from bopask.sim.answers import RecordScenes, read_manifest, record_T_world_from_cam
    from bopask.sim.config import SimConfig

    manifest = read_manifest(out)
    scenes = RecordScenes(BopDataset(manifest["source"]["root"]), manifest, SimConfig())
    errs = []
    for r in _records_of(out, "grasp"):
        t = r["target"]
        layout, view = scenes.layout_view(r)
        # The record and the rebuilt scene share the world frame: the view's pose is the record's.
        np.testing.assert_allclose(view.T_world_from_cam, t["T_world_from_cam"], atol=1e-9)
        assert layout.key == t["layout"]
        T_wc = record_T_world_from_cam(r, view)
        size = tuple(r["image_size"])
        pts = parse_grasp(r["answer"], size, detect_dialect(r["question"], size))
        k = next(k for k, g in view.gt_idx_of.items() if g == t["gt_idx"])
        g = lift_grasp_on_object(pts, view.K, T_wc, FRANKA_HAND, layout.objects[k])
        planned = T_wc @ np.asarray(t["T_cam_from_grasp"])
        assert g is not None
        T = g.T_world_from_grasp
        approach = np.degrees(np.arccos(np.clip(T[:3, 2] @ planned[:3, 2], -1, 1)))
        closing = np.degrees(np.arccos(np.clip(abs(T[:3, 0] @ planned[:3, 0]), -1, 1)))
        errs.append((np.linalg.norm(T[:3, 3] - planned[:3, 3]) * 1e3, max(approach, closing)))
    return np.array(errs)


def _assert_lifts_back(errs: np.ndarray) -> None:
    # Whole-pixel answers leave the depth along the view ray to the object's surface (where both pads touch
    # it, which a flat face leaves open) and, for a closing axis seen end-on, the axis itself: `generate`
    # asks only grasps whose points pin them down, so every answer as written comes back within 5 mm and 5°.
    assert np.all(errs[:, 0] <= 5.0) and np.all(errs[:, 1] <= 5.0), errs


def test_ground_truth_grasps_lift_back_to_the_planned_grasps(oracle_dataset) -> None:
    out, _, records = oracle_dataset
    errs = _lift_errors(out)
    assert len(errs) == sum(r["type"] == "grasp" for r in records) >= 6
    _assert_lifts_back(errs)


def test_ground_truth_paths_lift_back_to_the_planned_paths(oracle_dataset) -> None:
    from bopask.answers.dialects import detect_dialect
    from bopask.answers.parse import parse_points
    from bopask.io.bop import BopDataset
    from bopask.sim.answers import RecordScenes, read_manifest, record_T_world_from_cam
    from bopask.sim.config import SimConfig
    from bopask.sim.lift import lift_path

    out, _, records = oracle_dataset
    manifest = read_manifest(out)
    scenes = RecordScenes(BopDataset(manifest["source"]["root"]), manifest, SimConfig())
    trajectories = [r for r in records if r["type"] == "trajectory"]
    assert len(trajectories) >= 2
    for r in trajectories:
        t, size = r["target"], tuple(r["image_size"])
        _, view = scenes.layout_view(r)
        pts = parse_points(r["answer"], size, detect_dialect(r["question"], size))
        path = lift_path(pts, view.K, record_T_world_from_cam(r, view), heights_m=np.asarray(t["heights_m"]),
                         ref_path_2d=np.asarray(t["path_2d"]))
        # At the planner's own heights only the whole-pixel rounding of the answer is lost.
        assert np.abs(path - np.asarray(t["path_world"])).max() < 0.005, r["id"]


@pytest.mark.slow
def test_lifted_ground_truth_executes(oracle_dataset) -> None:
    from bopask.sim.run import simulate_predictions
    from bopask.sim.run_config import SimulatePredictionsConfig

    out, preds, records = oracle_dataset
    per = out / "per_sample.jsonl"
    res = simulate_predictions(SimulatePredictionsConfig(out, preds, reference=True, per_sample=per))
    n_grasp = sum(r["type"] == "grasp" for r in records)
    assert res["records"] == len(records) and res["grasp"]["n"] == n_grasp >= 6 and res["trajectory"]["n"] >= 2
    assert res["grasp"]["invalid"] == 0 and res["trajectory"]["invalid"] == 0
    for t in ("grasp", "trajectory"):
        assert res[t]["success_rate"] >= res[t]["planned_success_rate"] - 0.15, res
    rows = [json.loads(line) for line in per.open()]
    assert [r["id"] for r in rows] == [r["id"] for r in records]
    for row in rows:
        assert row["valid"] and (row["reason"] == "") == row["success"]
        assert ("T_world_from_grasp" if row["type"] == "grasp" else "path_world") in row["lifted"]


def _shifted(text: str, rec: dict) -> str:
    from bopask.answers.dialects import detect_dialect
    from bopask.answers.formats import format_answer, target_points

    size = tuple(rec["image_size"])
    pts = target_points(rec["type"], rec["target"]) + [SHIFT_PX, 0.0]
    return format_answer(rec["type"], pts, size, detect_dialect(rec["question"], size))


@pytest.mark.slow
def test_answers_shifted_40px_fail_more_often_than_the_ground_truth(oracle_dataset) -> None:
    from bopask.sim.answers import execute_answers, summarize_answers

    out, _, records = oracle_dataset
    gt = summarize_answers(execute_answers(out, {r["id"]: r["answer"] for r in records}))
    shifted = summarize_answers(execute_answers(out, {r["id"]: _shifted(r["answer"], r) for r in records}))
    assert shifted["robot_success_rate"] < gt["robot_success_rate"] - 0.2, (gt, shifted)
    assert shifted["grasp"]["success_rate"] < gt["grasp"]["success_rate"], (gt, shifted)


def test_unparsable_answers_are_invalid_and_fail(oracle_dataset) -> None:
    from bopask.sim.answers import execute_answers, summarize_answers

    out, _, records = oracle_dataset
    outcomes = execute_answers(out, {r["id"]: "I cannot tell." for r in records[:3]})
    res = summarize_answers(outcomes)
    assert res["records"] == 3 and res["robot_success_rate"] == 0.0
    assert all(not o.valid and not o.success and o.planned is None and o.reason == "unparsable" for o in outcomes)


@pytest.mark.slow
def test_verify_keeps_only_labels_that_execute(oracle_dataset, tmp_path, schema_path) -> None:
    import jsonschema

    from bopask.sim.answers import execute_answers, read_manifest, summarize_answers
    from bopask.sim.verify import verify_dataset

    src, _, records = oracle_dataset
    out = tmp_path / "qa"
    shutil.copytree(src, out)
    summary = verify_dataset(out)
    manifest = read_manifest(out)
    kept = _records(out)
    assert manifest["verification"] == summary and summary["checked"] == len(records)
    assert len(kept) == len(records) - summary["dropped"]
    assert manifest["counts"]["grasp"] + manifest["counts"]["trajectory"] == len(kept)
    assert summary["dropped_share"] <= 0.25, summary
    schema = json.loads(schema_path.read_text())
    for r in kept:
        jsonschema.validate(r, schema)
    # What is kept executes, by construction: the oracle answers of the kept records all succeed.
    res = summarize_answers(execute_answers(out, {r["id"]: r["answer"] for r in kept}))
    assert res["robot_success_rate"] == 1.0, res


@pytest.mark.slow
def test_lmo_frames_without_depth_execute(lmo_root, tmp_path) -> None:
    """LM-O frame 58 has no depth file: its records resolve to the layout generate built them in (its world
    frame from the posed models) and its answers lift on the models' surfaces and execute."""
    from bopask.qa.config import GenerateConfig
    from bopask.qa.generate import generate
    from bopask.sim.answers import execute_answers

    out = tmp_path / "qa"
    generate(GenerateConfig(root=lmo_root, out=out, frames=(3, 58), types=("grasp",), max_grasp=2, progress=False))
    records = [r for r in _records_of(out, "grasp") if r["im_id"] == 58]
    assert records and not (lmo_root / "test" / "000002" / "depth" / "000058.png").exists()
    _assert_lifts_back(_lift_errors(out))
    outcomes = execute_answers(out, {r["id"]: r["answer"] for r in records})
    assert [o.id for o in outcomes] == [r["id"] for r in records] and all(o.valid for o in outcomes)


def _records_of(out, t: str) -> list[dict]:
    return [json.loads(line) for p in sorted((out / "qa").glob(f"{t}-*.jsonl")) for line in p.open()]
