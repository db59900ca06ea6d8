"""`bopask grasps CAPTURE`: collision-free antipodal grasps per object of a capture, in the camera frame."""

from __future__ import annotations

from typing import Any

from bopask.app import app, config_command
from bopask.grasp.run import GraspsConfig, grasps


def _show(res: dict[str, Any], cfg: GraspsConfig) -> None:
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"grasps of {cfg.capture}")
    for c in ("object", "grasps", "best score", "best width [mm]", "best centre (u, v)"):
        t.add_column(c)
    for o in res["objects"]:
        g = o["grasps"][0] if o["grasps"] else None
        t.add_row(str(o["id"]), str(len(o["grasps"])), f"{g['score']:.3f}" if g else "-",
                  f"{1e3 * g['width_m']:.1f}" if g else "-",
                  "({:.0f}, {:.0f})".format(*g["points_2d"]["center"]) if g else "-")
    Console().print(t)


config_command(app, "grasps", GraspsConfig, grasps, _show,
               help="Antipodal, force-closure, collision-free grasps for the objects of a capture (camera frame).")
