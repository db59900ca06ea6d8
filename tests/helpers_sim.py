"""Bodies and grasps of known geometry for the sim tests: a box on the table, a top-down grasp; and
`layout_place_outcomes`, every object of a layout carried to the next along its planned path."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import trimesh

from bopask.geometry import make_T
from bopask.grasp.api import object_grasps
from bopask.grasp.gripper import FRANKA_HAND, Gripper
from bopask.grasp.types import Grasp
from bopask.io.models import ModelInfo, ObjectModel
from bopask.plan.api import plan_path
from bopask.scene import Layout, SceneObject
from bopask.sim.build import build_scene
from bopask.sim.config import SimConfig
from bopask.sim.place import pick_and_place, plan_carry

# Top-down grasp frame: closing axis x = world x, approach z = world −z (y = z × x = −y).
R_TOP_DOWN = np.stack([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]], axis=1)


def model_of(mesh: trimesh.Trimesh, obj_id: int = 1) -> ObjectModel:
    v = np.asarray(mesh.vertices, float)
    info = ModelInfo(obj_id, float(np.linalg.norm(np.ptp(v, 0))), v.min(0), np.ptp(v, 0))
    return ObjectModel(obj_id, v, np.asarray(mesh.faces, np.int64), info)


def box_layout(size_m: tuple[float, float, float], xy: tuple[float, float] = (0.0, 0.0)) -> Layout:
    """One box resting on the table at xy, its sides along the world axes."""
    obj = SceneObject(1, 0, make_T(np.eye(3), [xy[0], xy[1], size_m[2] / 2]), model_of(trimesh.creation.box(size_m)))
    return Layout("test/box", [obj], [])


def top_grasp(center: tuple[float, float, float], width_m: float) -> Grasp:
    return Grasp(make_T(R_TOP_DOWN, center), width_m, 1.0, np.zeros((2, 3)))


@dataclass(frozen=True)
class PlaceOutcome:
    """One planned pick-and-place: object `from_index` carried to above object `to_index`."""

    layout: str
    from_index: int
    to_index: int
    planned: bool  # a grasp and a path were found
    success: bool
    error_m: float | None
    knocked: tuple[int, ...]
    reachable: bool = True  # False: the arm could not follow the motion (IK failed)

    def to_json(self) -> dict:
        return asdict(self)


def layout_place_outcomes(layout: Layout, cfg: SimConfig, gripper: Gripper = FRANKA_HAND,
                          seed: int = 0) -> list[PlaceOutcome]:
    """Each object i in turn carried along the planned path to object (i + 1) mod n by its best grasp
    (an arm's: the best it can carry the object with, see `bopask.sim.place.plan_carry`)."""
    scene = build_scene(layout, gripper, cfg)
    n, out = len(layout.objects), []
    for i in range(n if n > 1 else 0):
        j = (i + 1) % n
        grasps = object_grasps(layout, i, gripper)
        path = plan_path(layout, i, j, seed=seed + i) if grasps else None
        if path is None:
            out.append(PlaceOutcome(layout.key, i, j, False, False, None, ()))
            continue
        c = plan_carry(scene, i, grasps, path)
        r = pick_and_place(scene, i, c.grasp, path, posture=c.posture, goal_index=j, spot=c.spot)
        out.append(PlaceOutcome(layout.key, i, j, True, r.success, r.error_m, r.knocked, r.reachable))
    return out
