"""`bopask world CAPTURE` / `bopask world ROOT --split S --scene N [--frame F]`: the estimated world frame."""

from __future__ import annotations

from typing import Any

import typer

from bopask.app import app, config_command
from bopask.world.run import WorldConfig, world


def _show(res: dict[str, Any], _cfg: WorldConfig) -> None:
    if "layouts" not in res:
        import numpy as np

        typer.echo(f"camera height {res['camera_height_m']:.3f} m, table normal (camera) "
                   f"{np.round(res['table_normal_cam'], 3).tolist()}, {res['inliers']} inliers, "
                   f"residual {res['residual_m'] * 1e3:.1f} mm")
        return
    for lay in res["layouts"]:
        hs = ", ".join(f"{v['im_id']}: {v['camera_height_m']:.3f} m" for v in lay["views"])
        typer.echo(f"{lay['key']} [{lay['world_source']}] {lay['objects']} objects; camera heights {hs}")
    for s in res["skipped"]:
        typer.echo(f"skipped {s['frame']}: {s['reason']}")


config_command(app, "world", WorldConfig, world, _show,
               help="Estimate the world frame (z up from the support plane) of a capture or of a BOP scene's layouts.")
