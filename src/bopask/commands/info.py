"""`bopask info ROOT`: what a BOP dataset holds and what it lacks."""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

import typer

from bopask.app import app, config_command
from bopask.io.info import InfoConfig


def _run(cfg: InfoConfig) -> dict[str, Any]:
    from bopask.io.info import dataset_info

    return dataset_info(cfg) | {"config": {k: str(v) for k, v in asdict(cfg).items()}}


def _show(res: dict[str, Any], _cfg: InfoConfig) -> None:
    from bopask.io.info import info_lines

    typer.echo("\n".join(info_lines(res)))


config_command(app, "info", InfoConfig, _run, _show,
               help="Show splits, scenes, frames and objects of a BOP dataset, and what is missing.")
