"""`bopask world CAPTURE` / `bopask world ROOT --split S --scene N [--frame F]`: the estimated world frame."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from bopask.app import app, emit_json
from bopask.errors import InputError

if TYPE_CHECKING:  # keep `bopask --help` fast: numpy is imported where it is used
    import numpy as np


@dataclass(frozen=True)
class WorldConfig:
    """What `bopask world` estimates: a capture's world frame, or a BOP scene's (one frame's) layouts."""

    path: Path  # a capture folder (holds camera.json), or a BOP dataset root when split and scene are given
    split: str | None = None
    scene: int | None = None
    frame: int | None = None
    seed: int = 0
    use_given_world: bool = False
    json: bool = False


def _view_json(T_world_from_cam: np.ndarray) -> dict:
    """SPEC's world keys of one view, derived from its pose (4, 4) [m]: the table normal is world z in the
    camera."""
    import numpy as np

    T = np.asarray(T_world_from_cam)
    return {"T_world_from_cam": T.tolist(), "table_normal_cam": T[2, :3].tolist(), "camera_height_m": float(T[2, 3])}


def world(cfg: WorldConfig) -> dict:
    """World frame of a capture (SPEC keys), or of every static layout of a BOP scene."""
    from bopask.io.capture import is_capture_folder, load_capture

    if cfg.split is None and cfg.scene is None and is_capture_folder(cfg.path):
        from bopask.world.capture import capture_world

        return capture_world(load_capture(cfg.path), cfg.seed).to_json()
    from bopask.io.bop import BopDataset
    from bopask.world.layouts import LayoutConfig, scene_layouts
    from bopask.world.resolve import FrameRef, resolve_frame, view_of

    if cfg.split is None or cfg.scene is None:
        raise InputError("neither a capture (no camera.json) nor given --split and --scene for a BOP root",
                         cfg.path)
    ds = BopDataset(cfg.path)
    skipped: list = []
    lcfg = LayoutConfig(use_given_world=cfg.use_given_world, seed=cfg.seed)
    if cfg.frame is None:
        layouts = scene_layouts(ds, cfg.split, cfg.scene, lcfg, skipped=skipped)
    else:  # the frame's layout, as generate builds it (InputError when the frame is unusable)
        layouts = [resolve_frame(ds, FrameRef(cfg.split, cfg.scene, cfg.frame), lcfg)[0]]
    out: dict = {"layouts": [], "skipped": [{"frame": e.path, "reason": e.message} for e in skipped]}
    for lay in layouts:
        fit = {} if lay.world_fit is None else {"residual_m": lay.world_fit.residual_m,
                                                "inliers": lay.world_fit.inliers}
        meta = fit | {"depth_frames": lay.depth_frames, "max_registration_dev_m": lay.max_registration_dev_m}
        out["layouts"].append({"key": lay.key, "world_source": lay.world_source, "objects": len(lay.objects),
                               "views": [{"im_id": v.im_id} | _view_json(v.T_world_from_cam) for v in lay.views]}
                              | meta)
    if cfg.frame is not None:
        lay = layouts[0]
        out = _view_json(view_of(lay, cfg.frame).T_world_from_cam) | {"inliers": int(lay.world_fit.inliers if lay.world_fit else 0),
                                                           "source": lay.world_source} | out
    return out


@app.command("world")
def world_cmd(path: Path = typer.Argument(..., help="capture folder, or BOP dataset root with --split/--scene"),
              split: str = typer.Option(None, "--split", help="BOP split (with a dataset root)"),
              scene: int = typer.Option(None, "--scene", help="BOP scene id"),
              frame: int = typer.Option(None, "--frame", help="only this image id"),
              seed: int = typer.Option(0, "--seed", help="RANSAC seed"),
              use_given_world: bool = typer.Option(False, "--use-given-world",
                                                   help="use cam_R_w2c/cam_t_w2c where given instead of estimating"),
              json: bool = typer.Option(False, "--json", help="print one JSON object")) -> None:
    """Estimate the world frame (z up from the support plane) of a capture or of a BOP scene's layouts."""
    cfg = WorldConfig(path, split, scene, frame, seed, use_given_world, json)
    res = world(cfg)
    if cfg.json:
        emit_json(res)
        return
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
