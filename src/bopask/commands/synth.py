"""`bopask synth OUT`: procedural table-top scenes in BOP format (the built-in data of the demo and tests)."""

from __future__ import annotations

from typing import Any

import typer

from bopask.app import app, config_command
from bopask.synth.config import SynthConfig


def _run(cfg: SynthConfig) -> dict[str, Any]:
    from bopask.synth.generate import synth

    return {"root": str(synth(cfg)), "split": cfg.split, "scenes": cfg.scenes, "frames": cfg.frames,
            "objects": cfg.objects, "seed": cfg.seed}


def _show(res: dict[str, Any], _cfg: object) -> None:
    typer.echo(f"wrote {res['scenes']} scenes x {res['frames']} frames x {res['objects']} objects to {res['root']}")


config_command(app, "synth", SynthConfig, _run, _show,
               help="Write synthetic grocery scenes on a table: models, RGB, depth, masks and BOP ground truth.")
