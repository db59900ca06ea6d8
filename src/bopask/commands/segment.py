"""`bopask segment CAPTURE --out mask.png`: the instance mask of a capture's objects, found without any mask."""

from __future__ import annotations

from typing import Any

import typer

from bopask.app import app, config_command
from bopask.world.run import SegmentConfig, segment


def _show(res: dict[str, Any], _cfg: SegmentConfig) -> None:
    typer.echo(f"wrote {res['mask']}: {res['objects']} objects")


config_command(app, "segment", SegmentConfig, segment, _show,
               help="Find the objects standing on the table (no mask needed) and write their instance-id mask.")
