"""`bopask score PREDICTIONS.jsonl --qa OUT`: SPEC's BOP-Ask metrics of model answers, per type and overall."""

from __future__ import annotations

import sys
from typing import Any

from bopask.app import app, config_command
from bopask.score.run import ScoreConfig, score
from bopask.score.table import ScoreDisplay, print_table


def _run(cfg: ScoreConfig) -> dict[str, Any]:
    res = score(cfg)
    for line in res.get("notes", []):  # one line each, on stderr, whatever the terminal's width
        sys.stderr.write(f"bopask: note: {line}\n")
    return res


def _show(res: dict[str, Any], _cfg: ScoreConfig, display: ScoreDisplay) -> None:
    print_table(res, published=display.published)


config_command(app, "score", ScoreConfig, _run, _show, display=ScoreDisplay,
               help="Score model answers with the published BOP-Ask metrics, per question type.")
