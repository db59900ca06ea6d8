"""What `bopask score` prints: at 80 columns no line is wider; the published BOP-Ask table only behind
`--published` and only with figures checked against the paper; a coordinate-dialect mismatch said in one line."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
from rich.console import Console

from bopask.answers.formats import format_answer, target_points
from bopask.score.run import ScoreConfig, score
from bopask.score.table import print_published
from helpers_score import SIZE, make_out, write_predictions


def _cli(*args: object, columns: int = 80) -> subprocess.CompletedProcess:
    env = {**os.environ, "COLUMNS": str(columns)}
    return subprocess.run([sys.executable, "-m", "bopask.cli", "score", *map(str, args)], capture_output=True,
                          text=True, timeout=120, env=env)


def _noisy(recs: list[dict], dialect: str, seed: int = 0) -> dict[str, str]:
    """Answers 3 px off the targets, written in `dialect` whatever the questions ask."""
    rng = np.random.default_rng(seed)
    out = {}
    for r in recs:
        if r["type"] in ("spatial", "depth"):
            out[r["id"]] = r["answer"]
        else:
            pts = target_points(r["type"], r["target"]) + rng.normal(0, 3, (len(target_points(r["type"], r["target"])), 2))
            out[r["id"]] = format_answer(r["type"], pts, SIZE, dialect, "list")
    return out


def test_score_fits_80_columns_and_hides_the_published_table(tmp_path):
    out, recs = make_out(tmp_path, scenes=3)
    preds = write_predictions(tmp_path / "my_vlm.jsonl", _noisy(recs, "pixel"))
    plain = _cli(preds, "--qa", out, "--by", "scene")
    assert plain.returncode == 0, plain.stderr
    assert "my_vlm.jsonl" in plain.stdout and "Human" not in plain.stdout and "GPT" not in plain.stdout
    assert "docs/metrics.md" in plain.stdout and "SPEC" not in plain.stdout
    published = _cli(preds, "--qa", out, "--published")
    assert published.returncode == 0, published.stderr
    # none of the packaged figures is checked against the paper yet: the option says so instead of showing them
    assert "none has been checked" in published.stdout and "Human" not in published.stdout
    for r in (plain, published):
        widths = [len(line) for line in r.stdout.splitlines()]
        assert widths and max(widths) <= 80, max(widths)
    assert plain.stderr == ""


def test_published_rows_hold_only_checked_figures():
    ref = {"label": "published on X", "source": "Paper, Table 3.", "metrics": {"pose.iou": "Pose IoU (%)",
           "grasp.nce": "Grasp NCE"}, "models": {"Human": {"pose.iou": 54.2, "grasp.nce": 1.1},
           "GPT-5": {"pose.iou": 9.0}}, "checked": {"Human": ["pose.iou"]}}
    res = {"types": {"pose": {"iou": 87.5}, "grasp": {"nce": 0.3}}}
    con = Console(width=80, record=True)
    print_published(con, res, "noisy-oracle baseline (not a model)", ref)
    text = con.export_text()
    assert "noisy-oracle baseline" in text and "87.50" in text and "54.20" in text
    assert "GPT-5" not in text and "Grasp NCE" not in text and "1.10" not in text
    assert max(len(x) for x in text.splitlines()) <= 80


def test_dialect_mismatch_is_said_in_one_line(tmp_path):
    """Questions ask normalized coordinates; the answers are in pixels: scored as asked every point lies
    hundreds of image widths away, and score says which dialect the answers are in."""
    out, recs = make_out(tmp_path, scenes=3, dialect="normalized")
    preds = write_predictions(tmp_path / "p.jsonl", _noisy(recs, "pixel"))
    res = score(ScoreConfig(preds, out))
    assert res["types"]["pose"]["iou"] == 0.0
    (note,) = res["notes"]
    assert "pixel coordinates" in note and "--coords pixel" in note and "\n" not in note
    r = _cli(preds, "--qa", out, "--json")
    assert r.returncode == 0 and r.stderr.count("\n") == 1 and "--coords pixel" in r.stderr
    fixed = score(ScoreConfig(preds, out, coords="pixel"))
    assert "notes" not in fixed and fixed["types"]["pose"]["iou"] > 50.0
    matching = write_predictions(tmp_path / "q.jsonl", _noisy(recs, "normalized"))
    assert "notes" not in score(ScoreConfig(matching, out))
    wild = write_predictions(tmp_path / "w.jsonl", {r["id"]: "[(1, 2), (3, 4)]" for r in recs})
    assert "notes" not in score(ScoreConfig(wild, out))
