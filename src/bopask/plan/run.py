"""`plan_command(PlanCommandConfig(...))` (`bopask plan`): a collision-free path carrying one object to the location of another.

Two inputs: a capture folder (objects are the mask's instance ids), or a BOP frame
(`ROOT --split S --scene N --frame F`, objects by obj_id, or by gt index with --from-gt / --to-gt).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from bopask.config import argument, option
from bopask.errors import InputError

if TYPE_CHECKING:  # keep `bopask --help` fast: the planner pulls numpy, scipy and trimesh
    from bopask.scene import Layout, View

BACKENDS = ("rrt", "ompl-rrt", "ompl-rrtconnect")  # `plan.api.Backend`, whose module is heavy to import


@dataclass(frozen=True)
class PlanCommandConfig:
    """What `bopask plan` plans: the objects to carry and to reach, in a capture or a BOP frame; clearance_m [m]."""

    target: Path = argument("capture folder, or BOP dataset root (with --split/--scene/--frame)")
    from_id: int | None = option(None, "object to move: instance id (capture) or obj_id (BOP)", flag="--from")
    to_id: int | None = option(None, "target object: instance id (capture) or obj_id (BOP)", flag="--to")
    from_gt: int | None = option(None, "BOP: object to move by gt index")  # in the frame's scene_gt
    to_gt: int | None = option(None, "BOP: target object by gt index")
    split: str | None = option(None, "BOP: split folder, e.g. test")
    scene: int | None = option(None, "BOP: scene id")
    frame: int | None = option(None, "BOP: image id")
    backend: str = option("rrt", "rrt | ompl-rrt | ompl-rrtconnect")  # a `plan.api.Backend`
    seed: int = option(0, "seed of the planner's sampling")
    clearance_m: float = option(0.02, "distance kept from obstacles [m]", flag="--clearance")
    use_given_world: bool = True  # BOP: cam_R_w2c/cam_t_w2c where given (as generate), else estimated

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise InputError(f"unknown backend {self.backend!r}; choose rrt, ompl-rrt or ompl-rrtconnect")
        if not self.clearance_m >= 0:
            raise InputError(f"--clearance must be at least 0 m, got {self.clearance_m}")


def _bop_layout(cfg: PlanCommandConfig) -> tuple[Layout, View]:
    """The layout of a BOP frame as `generate` builds it (world frame given, from depth, or from the
    models), and the frame's view in it."""
    from bopask.io.bop import BopDataset
    from bopask.world.layouts import LayoutConfig
    from bopask.world.resolve import FrameRef, resolve_frame

    if cfg.split is None or cfg.scene is None or cfg.frame is None:
        raise InputError("a BOP root needs --split, --scene and --frame", cfg.target)
    lcfg = LayoutConfig(use_given_world=cfg.use_given_world)  # cfg.seed is the planner's, not RANSAC's
    return resolve_frame(BopDataset(cfg.target), FrameRef(cfg.split, cfg.scene, cfg.frame), lcfg)


def _capture_layout(cfg: PlanCommandConfig) -> tuple[Layout, View]:
    from bopask.world.resolve import resolve_capture

    lay = resolve_capture(cfg.target)
    return lay, lay.views[0]


def _object_index(layout: Layout, view: View, obj_id: int | None, gt_idx: int | None, flag: str, path: Path) -> int:
    """Index into layout.objects of the object the view shows named by id (unique) or by its gt index
    in the view's frame."""
    shown = sorted(view.gt_idx_of, key=lambda k: view.gt_idx_of[k])
    have = [(layout.objects[k].obj_id, view.gt_idx_of[k]) for k in shown]
    if gt_idx is not None:
        hits = [k for k in shown if view.gt_idx_of[k] == gt_idx]
    elif obj_id is not None:
        hits = [k for k in shown if layout.objects[k].obj_id == obj_id]
    else:
        raise InputError(f"--{flag} or --{flag}-gt is required; objects (id, gt index): {have}", path)
    if not hits:
        raise InputError(f"no object with {'gt index' if gt_idx is not None else 'id'} "
                         f"{gt_idx if gt_idx is not None else obj_id}; objects (id, gt index): {have}", path)
    if len(hits) > 1:
        raise InputError(f"id {obj_id} names {len(hits)} objects; pick one with --{flag}-gt among "
                         f"{[view.gt_idx_of[k] for k in hits]}", path)
    return hits[0]


def plan_command(cfg: PlanCommandConfig) -> dict:
    """SPEC's plan result: T_world_from_cam, path_world, path_cam, path_2d (reference view), plus details."""
    import numpy as np

    from bopask.io.capture import is_capture_folder
    from bopask.plan.api import PlanConfig, plan_path
    from bopask.plan.project import project_path

    if not cfg.target.exists():
        raise InputError("does not exist", cfg.target)
    layout, view = _capture_layout(cfg) if is_capture_folder(cfg.target) else _bop_layout(cfg)
    lacking = [] if layout.capture is None else layout.capture.objects_without_depth
    no_depth = [i for i in (cfg.from_id, cfg.to_id) if i in lacking]
    if no_depth:  # in mask.png but dropped by capture_layout: say why rather than "no object"
        raise InputError(f"object {no_depth[0]} of mask.png has too few valid depth pixels to be used",
                         layout.capture.depth_path)
    if len(layout.objects) < 2:
        raise InputError(f"needs at least two objects, found {len(layout.objects)}", cfg.target)
    i = _object_index(layout, view, cfg.from_id, cfg.from_gt, "from", cfg.target)
    j = _object_index(layout, view, cfg.to_id, cfg.to_gt, "to", cfg.target)
    if i == j:
        raise InputError("--from and --to name the same object", cfg.target)
    path = plan_path(layout, i, j, PlanConfig(clearance_m=cfg.clearance_m, backend=cfg.backend), cfg.seed)
    out: dict = {"T_world_from_cam": np.asarray(view.T_world_from_cam).tolist()}
    if path is None:
        return out | {"path_world": [], "path_cam": [], "path_2d": [], "found": False}
    path_cam, path_2d = project_path(view, path)
    return out | {"path_world": path.tolist(), "path_cam": path_cam.tolist(), "path_2d": path_2d.tolist(),
                  "found": True,
                  "from": {"id": layout.objects[i].obj_id, "gt_idx": view.gt_idx_of[i]},
                  "to": {"id": layout.objects[j].obj_id, "gt_idx": view.gt_idx_of[j]},
                  "length_m": float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()),
                  "world_source": layout.world_source, "backend": cfg.backend, "seed": cfg.seed}
