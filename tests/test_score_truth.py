"""The truth `score` uses is each record's `answer` as written: a model that reproduces the labels of a
generated dataset (synthetic scenes and real LM-O) scores exactly IoU 100, NCE 0 and every rate 100."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bopask.answers.records import iter_records, write_jsonl
from bopask.qa.config import GenerateConfig
from bopask.qa.generate import generate
from bopask.score.run import ScoreConfig, score
from bopask.score.scorer import METRICS

PERFECT = {"iou": 100.0, "nce": 0.0, "nce_sym": 0.0, "dist_px": 0.0}  # every other metric is a rate: 100


def _score_own_answers(out: Path, tmp: Path) -> dict:
    recs = list(iter_records(out))
    preds = write_jsonl(tmp / "gt.jsonl", ({"id": r["id"], "prediction": r["answer"]} for r in recs))
    assert preds == len(recs)
    return score(ScoreConfig(tmp / "gt.jsonl", out))


def _assert_perfect(res: dict, types: set[str]) -> None:
    assert set(res["types"]) == types
    assert res["overall"]["invalid"] == 0
    for t, row in res["types"].items():
        for m in METRICS[t]:
            assert row[m] == PERFECT.get(m, 100.0), (t, m, row[m])  # exactly, not approximately


@pytest.mark.slow
def test_gt_answers_score_perfectly_on_synthetic_scenes(synth_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "qa"
    generate(GenerateConfig(root=synth_root, split="test", out=out, progress=False, dataset_name="synth"))
    # the float targets differ from the integer answers: scoring against them could not be exact
    first = json.loads((out / "qa" / "pose-00000.jsonl").read_text().splitlines()[0])
    assert first["target"]["corners_2d"][0] != [round(v) for v in first["target"]["corners_2d"][0]]
    _assert_perfect(_score_own_answers(out, tmp_path), {"pose", "grasp", "trajectory", "rearrangement",
                                                         "spatial", "depth"})


@pytest.mark.slow
def test_gt_answers_score_perfectly_on_lmo(lmo_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "qa"
    generate(GenerateConfig(root=lmo_root, split="test", frames=(3,), out=out, progress=False))
    _assert_perfect(_score_own_answers(out, tmp_path), {"pose", "grasp", "trajectory", "spatial", "depth"})


def test_the_written_answer_is_the_truth(synth_root: Path, tmp_path: Path) -> None:
    """Moving a record's answer by 10 px moves the truth: the same prediction now scores below 100."""
    out = tmp_path / "qa"
    generate(GenerateConfig(root=synth_root, split="test", scenes=(0,), out=out, progress=False,
                            types=("pose",), dataset_name="synth"))
    path = out / "qa" / "pose-00000.jsonl"
    recs = [json.loads(x) for x in path.read_text().splitlines()]
    preds = tmp_path / "p.jsonl"
    write_jsonl(preds, ({"id": r["id"], "prediction": r["answer"]} for r in recs))
    for r in recs:
        pts = json.loads(r["answer"])["bbox"]
        r["answer"] = json.dumps({"bbox": [[u + 10, v] for u, v in pts]})
    write_jsonl(path, recs)
    iou = score(ScoreConfig(preds, out))["types"]["pose"]["iou"]
    assert 0.0 < iou < 100.0
    assert score(ScoreConfig(preds, out))["types"]["pose"]["iou"] == pytest.approx(iou)
