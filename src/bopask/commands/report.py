"""`bopask report OUT [--predictions P.jsonl]`: a static HTML report of a dataset that opens offline."""

from __future__ import annotations

from pathlib import Path

import typer

from bopask.app import app, emit_json
from bopask.errors import InputError


@app.command()
def report(out: Path = typer.Argument(..., help="dataset folder written by `bopask generate` (holds qa/)"),
           predictions: Path | None = typer.Option(None, "--predictions", help='JSONL of {"id", "prediction"} to score and show'),
           per_type: int = typer.Option(12, "--per-type", help="gallery samples per question type"),
           worst: int = typer.Option(6, "--worst", help="worst cases shown per type (with --predictions)"),
           coords: str | None = typer.Option(None, "--coords", help="coordinate dialect of the predictions (default: as asked)"),
           seed: int = typer.Option(0, "--seed", help="seed of the gallery's sample"),
           json: bool = typer.Option(False, "--json", help="print one JSON object")) -> None:
    """Write OUT/report/index.html: statistics with plots, a filterable gallery of overlays, and scores."""
    from bopask.io.images import read_json
    from bopask.viz.report import ReportConfig, write_report

    if (out / "manifest.json").is_file() and not isinstance(read_json(out / "manifest.json"), dict):
        raise InputError("not a manifest written by `bopask generate` (must be a JSON object)", out / "manifest.json")
    cfg = ReportConfig(out=out, predictions=predictions, per_type=per_type, worst=worst, seed=seed, coords=coords)
    index = write_report(cfg)
    if json:
        emit_json({"report": str(index), "thumbnails": len(list(index.parent.glob("img/*.png")))})
    else:
        typer.echo(f"report: {index}")
