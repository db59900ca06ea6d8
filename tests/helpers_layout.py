"""A BOP frame as a one-view Layout in a world frame the test gives (no tests here): the package resolves
frames with `bopask.world.resolve` alone; tests and benches that fix the world frame themselves use this."""

from __future__ import annotations

import numpy as np

from bopask.io.bop import Frame
from bopask.io.models import ModelSet
from bopask.scene import Layout, SceneObject, View


def layout_from_frame(frame: Frame, models: ModelSet, T_world_from_cam: np.ndarray, world_source: str = "given",
                      key: str | None = None) -> Layout:
    """A one-view Layout of a BOP frame's GT instances, posed in the given world frame.

    Instances whose model is missing from `models` are left out (the caller reports them).
    """
    objects = []
    gt_idx_of = {}
    for inst in frame.instances:
        if inst.obj_id not in models:
            continue
        gt_idx_of[len(objects)] = inst.gt_idx
        objects.append(SceneObject(inst.obj_id, inst.gt_idx, T_world_from_cam @ inst.T_cam_from_model,
                                   models.get(inst.obj_id)))
    view = View(frame.im_id, frame.camera.K, frame.camera.width, frame.camera.height, T_world_from_cam,
                gt_idx_of, frame)
    return Layout(key or f"{frame.key}/layout", objects, [view], None, world_source)
