"""`bopask report --executed`: the outcomes `bopask simulate predictions --per-sample` wrote, per card and as
the execution rate per type beside the 2D scores, read from the real outputs of both commands."""

from __future__ import annotations

import json
import re
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest

from helpers_cli import BOPASK

pytest.importorskip("mujoco")

pytestmark = pytest.mark.slow


class _Cards(HTMLParser):
    """Each card's id and executed outcome, and the rows of the scores table."""

    def __init__(self) -> None:
        super().__init__()
        self.executed: dict[str, str | None] = {}
        self.rows: list[list[str]] = []
        self._card: str | None = None
        self._cell: list[str] | None = None
        self._in_scores = False

    def handle_starttag(self, tag: str, attrs: list) -> None:
        a = dict(attrs)
        if tag == "article":
            self._card = a["data-id"]
            self.executed.setdefault(self._card, None)
        elif tag == "div" and "data-executed" in a and self._card is not None:
            self.executed[self._card] = a["data-executed"]
        elif tag == "table" and a.get("id") == "scores-table":
            self._in_scores = True
        elif tag == "tr" and self._in_scores:
            self.rows.append([])
        elif tag in ("td", "th") and self._in_scores:
            self._cell = []

    def handle_endtag(self, tag: str) -> None:
        if tag == "article":
            self._card = None
        elif tag == "table":
            self._in_scores = False
        elif tag in ("td", "th") and self._cell is not None:
            self.rows[-1].append("".join(self._cell))
            self._cell = None

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell.append(data)


def _run(*args: object) -> str:
    p = subprocess.run([*BOPASK, *map(str, args)], capture_output=True, text=True, check=False)
    assert p.returncode == 0, p.stderr
    return p.stdout


@pytest.fixture(scope="module")
def executed_report(synth_root, tmp_path_factory):
    """generate (grasp, trajectory; frame 0) → oracle answers for a few records, one of them unreadable →
    simulate predictions --per-sample → report --predictions --executed."""
    tmp = tmp_path_factory.mktemp("report_exec")
    out = tmp / "qa"
    _run("generate", synth_root, "--out", out, "--frames", "0", "--types", "grasp,trajectory", "--no-progress")
    _run("baseline", out, "--kind", "oracle", "--out", tmp / "oracle.jsonl")
    oracle = [json.loads(line) for line in (tmp / "oracle.jsonl").read_text().splitlines()]
    grasps = [p for p in oracle if "/grasp/" in p["id"]][:3]
    paths = [p for p in oracle if "/trajectory/" in p["id"]][:1]
    chosen = grasps[:2] + paths + [{"id": grasps[2]["id"], "prediction": "I cannot tell."}]
    preds = tmp / "preds.jsonl"
    preds.write_text("".join(json.dumps(p) + "\n" for p in chosen))
    summary = json.loads(_run("simulate", "predictions", out, "--predictions", preds, "--json",
                              "--per-sample", tmp / "executed.jsonl"))
    _run("report", out, "--predictions", preds, "--executed", tmp / "executed.jsonl", "--per-type", "50")
    rows = [json.loads(line) for line in (tmp / "executed.jsonl").read_text().splitlines()]
    page = _Cards()
    page.feed((out / "report" / "index.html").read_text(encoding="utf-8"))
    return summary, rows, page, out


def test_each_card_shows_its_executed_outcome(executed_report) -> None:
    _, rows, page, _ = executed_report
    assert len(rows) == 4
    for r in rows:
        assert r["id"] in page.executed
        want = "success" if r["success"] else f"{'failed' if r['valid'] else 'not executed'}: {r['reason']}"
        assert page.executed[r["id"]] == want
    unreadable = [r for r in rows if not r["valid"]]
    assert len(unreadable) == 1 and page.executed[unreadable[0]["id"]] == "not executed: unparsable"
    # cards whose answers were not executed (no prediction for them) show no outcome
    assert sum(v is not None for v in page.executed.values()) == 4


def test_scores_table_has_the_execution_rate_beside_the_2d_metrics(executed_report) -> None:
    summary, _, page, _ = executed_report
    head, *body = page.rows
    assert "executed" in head and "executed_success" in head and "sr" in head
    cells = {row[0]: dict(zip(head, row, strict=True)) for row in body}
    for t in ("grasp", "trajectory"):
        assert int(cells[t]["executed"]) == summary[t]["n"]
        assert float(cells[t]["executed_success"]) == pytest.approx(100 * summary[t]["success_rate"], abs=0.05)
    assert cells["grasp"]["executed"] == "3"
    assert re.fullmatch(r"[0-9.]+", cells["grasp"]["sr"])  # the 2D score still sits in the same row


def test_executed_file_that_is_not_per_sample_output_is_bad_input(executed_report, tmp_path: Path) -> None:
    out = executed_report[3]
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"id": "x", "prediction": "y"}\n')
    for path, says in ((bad, "line 1: not a `simulate predictions --per-sample` row"),
                       (tmp_path / "absent.jsonl", "file not found")):
        p = subprocess.run([*BOPASK, "report", str(out), "--executed", str(path)],
                           capture_output=True, text=True, check=False)
        assert p.returncode == 2 and "Traceback" not in p.stderr
        assert len(p.stderr.strip().splitlines()) == 1 and str(path) in p.stderr and says in p.stderr, p.stderr
