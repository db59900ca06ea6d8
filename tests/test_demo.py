"""`bopask demo`: the whole pipeline on the built-in synthetic scene ends with a report."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bopask.viz.demo import DemoConfig, demo

pytestmark = pytest.mark.slow


def test_demo_writes_dataset_predictions_and_report(tmp_path: Path) -> None:
    paths = demo(DemoConfig(out=tmp_path / "demo"))
    qa = paths["question-answer dataset"]
    manifest = json.loads((qa / "manifest.json").read_text())
    assert manifest["records"] > 0 and sum(manifest["counts"].values()) == manifest["records"]
    n_pred = sum(1 for _ in open(paths["predictions"]))
    assert n_pred == manifest["records"]
    html = paths["report"].read_text()
    assert paths["report"].name == "index.html" and "<html" in html.lower()


def test_demo_ends_with_next_steps(tmp_path: Path) -> None:
    from bopask.viz.demo import next_steps

    paths = demo(DemoConfig(out=tmp_path / "demo"))
    steps = next_steps(paths)
    assert str(paths["report"]) in steps[0] and any("bopask generate ROOT" in s for s in steps)
    assert any("bopask ask CAPTURE" in s for s in steps) and any("bopask predict" in s for s in steps)
