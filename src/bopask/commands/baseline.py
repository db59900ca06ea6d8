"""`bopask baseline OUT --kind oracle|noisy-oracle|center|random --out P.jsonl`: predictions from targets."""

from __future__ import annotations

from typing import Any

import typer

from bopask.app import app, config_command
from bopask.predict.baseline import BaselineConfig, baseline


def _show(res: dict[str, Any], _cfg: object) -> None:
    typer.echo(f"wrote {res['predictions']} {res['config']['kind']} predictions to {res['out']}")


config_command(app, "baseline", BaselineConfig, baseline, _show,
               help="Write baseline predictions from the dataset's own targets (to calibrate the metrics).")
