"""`grasps(GraspsConfig(capture))`: SPEC's grasps of a capture's objects, in the camera frame (`bopask grasps`).
Light to import: Open3D and trimesh are loaded by the function."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bopask.config import argument, option
from bopask.errors import InputError


@dataclass(frozen=True)
class GraspsConfig:
    """What `bopask grasps` computes: the capture folder, one object (instance id) or all, grasps per object."""

    capture: Path = argument("capture folder (camera.json, rgb, depth[, mask.png])")
    object: int | None = option(None, "instance id in mask.png, or of `bopask segment` without one (default: all)")
    top: int = option(5, "grasps per object")
    seed: int = option(0, "sampling seed")

    def __post_init__(self) -> None:
        if self.top < 1:
            raise InputError(f"--top must be at least 1, got {self.top}")


def grasps(cfg: GraspsConfig) -> dict:
    """SPEC's `grasps` object: the gripper, and per object its best grasps (best first) in the camera
    frame with their contacts and the 5 projected keypoints [px]; per object also `depth_coverage` (share
    of its mask with valid depth), `flagged` (its depth is unreliable: no grasps are made up) and, when it
    has no grasp, the `reason`."""
    from bopask.geometry import transform_points
    from bopask.grasp.api import GraspConfig, no_grasp_reason, object_grasps, unreliable_depth
    from bopask.grasp.gripper import FRANKA_HAND, keypoints_2d
    from bopask.io.capture import load_capture
    from bopask.world.capture import capture_layout

    cap = load_capture(cfg.capture)
    layout = capture_layout(cap, seed=cfg.seed)  # without mask.png, on the segmented objects
    ids, inputs = [o.obj_id for o in layout.objects], layout.capture
    assert inputs is not None
    source = "mask.png" if inputs.mask_source == "file" else "the segmented mask (no mask.png)"
    if cfg.object is not None and cfg.object not in ids:
        why = "too few valid depth pixels" if cfg.object in inputs.objects_without_depth else f"not in {source}"
        raise InputError(f"no object {cfg.object} with depth in {source} ({why}; have {ids})", cfg.capture / "mask.png")
    view = layout.views[0]
    T_cam_from_world = view.T_cam_from_world
    gcfg = GraspConfig(top_k=cfg.top, seed=cfg.seed)
    out = []
    for i, obj in enumerate(layout.objects):
        if cfg.object is not None and obj.obj_id != cfg.object:
            continue
        rows = []
        for g in object_grasps(layout, i, FRANKA_HAND, gcfg):
            T_cam_from_grasp = T_cam_from_world @ g.T_world_from_grasp
            rows.append({"T_cam_from_grasp": T_cam_from_grasp.tolist(), "width_m": g.width_m, "score": g.score,
                         "contacts_cam": transform_points(T_cam_from_world, g.contacts_world).tolist(),
                         "points_2d": keypoints_2d(T_cam_from_grasp, g.width_m, view.K, FRANKA_HAND)})
        depth = inputs.object_depth.get(obj.obj_id, {})
        row = {"id": obj.obj_id, "grasps": rows, "depth_coverage": depth.get("depth_coverage"),
               "flagged": unreliable_depth(layout, i) is not None}
        out.append(row | ({} if rows else {"reason": no_grasp_reason(layout, i, FRANKA_HAND, gcfg)}))
    return {"gripper": FRANKA_HAND.spec_json(), "objects": out,
            "T_world_from_cam": np.asarray(view.T_world_from_cam).tolist(),
            "objects_without_depth": inputs.objects_without_depth, "mask_source": inputs.mask_source}
