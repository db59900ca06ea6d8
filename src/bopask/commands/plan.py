"""`bopask plan`: a collision-free path carrying one object to the location of another.

Two inputs: a capture folder (objects are the mask's instance ids), or a BOP frame
(`ROOT --split S --scene N --frame F`, objects by obj_id, or by gt index with --from-gt / --to-gt).
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any

import typer

from bopask.app import app, config_command
from bopask.plan.run import PlanCommandConfig


def _run(cfg: PlanCommandConfig) -> dict[str, Any]:
    from bopask.plan.run import plan_command

    return plan_command(cfg) | {"config": {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(cfg).items()}}


def _show(res: dict[str, Any], _cfg: PlanCommandConfig) -> None:
    if not res["found"]:
        typer.echo("no collision-free path found")
        raise typer.Exit(1)  # as a shell sees it; `--json` says `"found": false` and exits 0
    typer.echo(f"path of {len(res['path_world'])} waypoints, {res['length_m']:.3f} m")
    for w, uv in zip(res["path_world"], res["path_2d"], strict=True):
        typer.echo(f"  world [{w[0]:+.3f} {w[1]:+.3f} {w[2]:+.3f}] m   pixel ({uv[0]:.1f}, {uv[1]:.1f})")


config_command(app, "plan", PlanCommandConfig, _run, _show,
               help="Plan a collision-free path from above one object to above another; world, camera and pixel points.")
