"""`bopask predict OUT --endpoint URL --model NAME`: ask an OpenAI-compatible model every question."""

from __future__ import annotations

from typing import Any

import typer

from bopask.app import app, config_command
from bopask.predict.runner import PredictConfig, predict


def _show(res: dict[str, Any], _cfg: object) -> None:
    typer.echo(f"{res['answered']} answered, {res['already_answered']} already answered, "
               f"{res['failed']} failed → {res['out']}")
    for e in res["errors"]:
        typer.echo(f"  {e}", err=True)


def _status(res: dict[str, Any]) -> int:
    # Unanswered questions stay unanswered in the file: a rerun asks them again. Say so by the status.
    return 1 if res["failed"] else 0


config_command(app, "predict", PredictConfig, predict, _show, status=_status,
               help="Send each question with its image to a chat endpoint; append answers, resuming a killed run.")
