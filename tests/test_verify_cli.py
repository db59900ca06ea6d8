"""`bopask verify OUT` and `bopask generate --verify-sim` through the CLI, on the grasp questions of one
synthetic frame where every other answer was shifted 40 px: the records dropped are exactly those whose
planned grasp or written answer fails in `simulate predictions --reference`, the manifest carries the
dropped share, `--mark` keeps every record marked, and the same dataset verifies to the same bytes."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from helpers_cli import BOPASK

pytest.importorskip("mujoco")

pytestmark = pytest.mark.slow  # ~16 grasp executions in subprocesses: over a minute on a loaded machine

SHIFT_PX = 40.0


def _run(*args: object) -> str:
    p = subprocess.run([*BOPASK, *map(str, args)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return p.stdout


def _lines(out: Path) -> list[str]:
    return [line for p in sorted((out / "qa").glob("grasp-*.jsonl")) for line in p.read_text().splitlines()]


def _records(out: Path) -> list[dict]:
    return [json.loads(line) for line in _lines(out)]


def _files(out: Path) -> dict[str, bytes]:
    """Every file verify may write: the record shards and the manifest."""
    return {p.name: p.read_bytes() for p in [*sorted((out / "qa").iterdir()), out / "manifest.json"]}


def _shifted(rec: dict) -> str:
    from bopask.answers.dialects import detect_dialect
    from bopask.answers.formats import format_answer, target_points

    size = tuple(rec["image_size"])
    pts = target_points(rec["type"], rec["target"]) + [SHIFT_PX, 0.0]
    return format_answer(rec["type"], pts, size, detect_dialect(rec["question"], size))


@pytest.fixture(scope="module")
def generated(synth_root: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("verify_cli") / "plain"
    _run("generate", synth_root, "--scenes", "1", "--frames", "0", "--types", "grasp", "--out", out, "--no-progress")
    return out


@pytest.fixture(scope="module")
def tampered(generated: Path) -> tuple[Path, set[str]]:
    """A copy of `generated` whose odd grasp records answer 40 px off their grasp (in the one shard)."""
    from bopask.qa.generate import record_line

    out = generated.parent / "tampered"
    shutil.copytree(generated, out)
    shards = sorted((out / "qa").glob("grasp-*.jsonl"))
    assert len(shards) == 1
    recs = _records(out)
    shifted = {r["id"] for r in recs[1::2]}
    shards[0].write_text("".join(record_line(r | {"answer": _shifted(r)} if r["id"] in shifted else r) for r in recs))
    return out, shifted


def test_verify_drops_exactly_the_labels_that_fail_in_simulation(tampered) -> None:
    src, shifted = tampered
    recs = _records(src)
    assert len(recs) >= 3
    # independent truth: each record's own answer executed by `simulate predictions`, its planned grasp beside it
    preds, per = src.parent / "answers.jsonl", src.parent / "per_sample.jsonl"
    preds.write_text("".join(json.dumps({"id": r["id"], "prediction": r["answer"]}) + "\n" for r in recs))
    _run("simulate", "predictions", src, "--predictions", preds, "--reference", "--per-sample", per, "--no-progress")
    rows = {row["id"]: row for row in map(json.loads, per.read_text().splitlines())}
    assert list(rows) == [r["id"] for r in recs]
    failing = {i for i, row in rows.items() if not (row["success"] and row["planned"])}
    assert failing & shifted and set(rows) - failing, rows  # some labels fail, some execute

    runs = []
    for name in ("drop", "drop_again"):
        out = src.parent / name
        shutil.copytree(src, out)
        runs.append((out, json.loads(_run("verify", out, "--json", "--no-progress"))))
    (out, summary), (again, _) = runs
    assert _files(out) == _files(again)  # same dataset, same bytes

    kept = set(_lines(out))
    assert kept == {line for line in _lines(src) if json.loads(line)["id"] not in failing}  # records as they were
    assert [json.loads(line)["id"] for line in _lines(out)] == [r["id"] for r in recs if r["id"] not in failing]
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["verification"] == summary and summary["mode"] == "drop"
    g = summary["grasp"]
    assert (g["checked"], g["dropped"]) == (len(recs), len(failing))
    assert summary["dropped_share"] == pytest.approx(len(failing) / len(recs))
    assert g["planned_failed"] == sum(not row["planned"] for row in rows.values())
    assert g["answer_failed"] == sum(not row["success"] for row in rows.values())
    assert manifest["counts"]["grasp"] == len(kept) and manifest["records"] == sum(manifest["counts"].values())
    assert [e["file"] for e in manifest["shards"] if e["type"] == "grasp"] == manifest["files"]["grasp"]
    assert sum(e["records"] for e in manifest["shards"] if e["type"] == "grasp") == len(kept)

    marked = src.parent / "mark"
    shutil.copytree(src, marked)
    m_summary = json.loads(_run("verify", marked, "--mark", "--json", "--no-progress"))
    assert m_summary == summary | {"mode": "mark"}
    m_recs = _records(marked)
    assert [r["id"] for r in m_recs] == [r["id"] for r in recs]
    for r, before in zip(m_recs, recs, strict=True):
        row = rows[r["id"]]
        assert r["target"].pop("executed") == {"planned": row["planned"], "answer": row["success"]}
        assert r == before
    assert json.loads((marked / "manifest.json").read_text())["counts"]["grasp"] == len(recs)


def test_generate_verify_sim_is_generate_then_verify(generated, synth_root) -> None:
    out = generated.parent / "verified"
    shutil.copytree(generated, out)
    summary = json.loads(_run("verify", out, "--json", "--no-progress"))
    direct = generated.parent / "direct"
    manifest = json.loads(_run("generate", synth_root, "--scenes", "1", "--frames", "0", "--types", "grasp",
                               "--out", direct, "--verify-sim", "--json", "--no-progress"))
    assert manifest["verification"] == summary
    assert json.loads((direct / "manifest.json").read_text())["verification"] == summary
    assert {k: v for k, v in _files(direct).items() if k != "manifest.json"} == \
        {k: v for k, v in _files(out).items() if k != "manifest.json"}
    assert summary["grasp"]["checked"] == len(_records(generated)) >= 3
