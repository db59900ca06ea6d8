"""`bopask world` and `bopask segment` on their configs: a capture's (or a BOP scene's) world frame, and a
capture's objects found above the table without a mask. Light to import: Open3D is loaded by the functions."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from bopask.config import argument, option
from bopask.errors import InputError

if TYPE_CHECKING:  # keep `bopask --help` fast: numpy is imported where it is used
    import numpy as np


@dataclass(frozen=True)
class WorldConfig:
    """What `bopask world` estimates: a capture's world frame, or a BOP scene's (one frame's) layouts."""

    # a capture folder (holds camera.json), or a BOP dataset root when split and scene are given
    path: Path = argument("capture folder, or BOP dataset root with --split/--scene")
    split: str | None = option(None, "BOP split (with a dataset root)")
    scene: int | None = option(None, "BOP scene id")
    frame: int | None = option(None, "only this image id")
    seed: int = option(0, "RANSAC seed")
    use_given_world: bool = option(False, "use cam_R_w2c/cam_t_w2c where given instead of estimating")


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


@dataclass(frozen=True)
class SegmentConfig:
    """What `bopask segment` reads (a capture folder; its own mask.png is ignored) and writes (a PNG)."""

    capture: Path = argument("capture folder (camera.json, rgb, depth)")
    out: Path = option(help="instance mask PNG to write")
    seed: int = option(0, "RANSAC seed of the table plane")

    def __post_init__(self) -> None:
        if Path(self.out).is_dir():
            raise InputError("--out is a folder: give the PNG file to write", self.out)


def segment(cfg: SegmentConfig) -> dict:
    """Segment the objects on the table of a capture and write their instance mask (uint8 PNG, or uint16 beyond
    255 objects; 0 = background, ids 1..N left to right). Returns what was written and measured."""
    import numpy as np

    from bopask.io.capture import load_capture
    from bopask.io.images import write_png
    from bopask.world.unmasked import segment_capture

    seg = segment_capture(load_capture(cfg.capture), cfg.seed)
    n = int(seg.instance_mask.max())
    write_png(cfg.out, seg.instance_mask.astype(np.uint8 if n <= 255 else np.uint16))
    pixels = np.bincount(seg.instance_mask.ravel(), minlength=n + 1)[1:]
    return {"mask": str(cfg.out), "objects": n, "pixels": [int(p) for p in pixels],
            "table_noise_m_at_1m": seg.noise_m_at_1m, "dropped": seg.dropped}
