"""`bopask report OUT [--predictions P.jsonl]`: a static HTML report of a dataset that opens offline."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from bopask.app import app, config_command
from bopask.viz.report import ReportConfig


def _run(cfg: ReportConfig) -> dict[str, Any]:
    from bopask.viz.report import write_report

    index = write_report(cfg)
    return {"report": str(index), "thumbnails": len(list(index.parent.glob("img/*.png")))}


def _show(res: dict[str, Any], _cfg: object) -> None:
    typer.echo(f"report: {Path(res['report'])}")


config_command(app, "report", ReportConfig, _run, _show,
               help="Write OUT/report/index.html: statistics with plots, a filterable gallery of overlays, and scores.")
