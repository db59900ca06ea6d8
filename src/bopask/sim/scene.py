"""A compiled MuJoCo scene of a Layout (`SimScene`) and the driver protocol of its hand (`HandDriver`).

What moves the hand is chosen once, when the scene is built (`bopask.sim.build.build_scene`): a
floating hand welded to a mocap target (`bopask.sim.floating.FloatingHand`) or the hand on a Panda arm
moved along joint paths found by IK (`bopask.sim.arm_drive.ArmDriver`). Everything above (`hand`,
`trial`, `place`) drives the hand through this protocol and never asks which kind it is.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from bopask.geometry import transform_points
from bopask.grasp.gripper import Gripper
from bopask.scene import Layout
from bopask.sim.config import SimConfig
from bopask.sim.mjcf import Fixture


class Unreachable(Exception):
    """The driver cannot put the hand at a pose (an arm's IK did not converge within the tolerances)."""


class HandDriver(ABC):
    """How the hand of a SimScene is moved. Poses are the grasp frame's T_world_from_hand (4, 4) [m]."""

    # Arm postures (7,) [rad] a carry may be planned in (`place.plan_carry`); none: every grasp is
    # reached the same way.
    postures: tuple[np.ndarray, ...] = ()

    @abstractmethod
    def reset(self, scene: SimScene) -> None:
        """After mj_resetData: the driver's joints and targets where a trial starts."""

    @abstractmethod
    def set_pose(self, scene: SimScene, T_world_from_hand: np.ndarray) -> None:
        """Bring the hand to T_world_from_hand, at rest. Raises Unreachable."""

    @abstractmethod
    def position(self, scene: SimScene) -> np.ndarray:
        """The commanded origin (3,) [m] of the hand's grasp frame in the world."""

    @abstractmethod
    def follow(self, scene: SimScene, positions_world: np.ndarray) -> None:
        """Move the hand origin through positions_world (S, 3) [m], one physics step each, orientation
        kept. Raises Unreachable."""

    @property
    def posture(self) -> np.ndarray | None:
        """The posture (7,) [rad] the driver parks in and is guided by; None: it has none."""
        return None

    def set_posture(self, q: np.ndarray) -> None:
        """Park in q (7,) [rad] from the next reset on (only a driver with `postures`)."""
        raise ValueError(f"{type(self).__name__} has no posture")

    def motion_clear(self, scene: SimScene, T_world_from_hand: np.ndarray, positions_world: np.ndarray,
                     skip_body: int, finger_m: float | None = None) -> bool:
        """Whether reaching T_world_from_hand and then moving through positions_world (K, 3) [m] hits
        nothing but body skip_body (fingers open finger_m [m] each); a driver without `postures` is
        never asked."""
        raise ValueError(f"{type(self).__name__} plans no motion")


@dataclass
class SimScene:
    """A compiled scene: `model`, `data` (mujoco), the ids that the trials read, and its hand's driver."""

    layout: Layout
    model: mujoco.MjModel
    data: mujoco.MjData
    object_body_ids: list[int]  # per Layout.objects index
    object_masses_kg: list[float]
    finger_geom_ids: tuple[int, int]  # left (−x), right (+x)
    finger_qpos_adr: tuple[int, int]
    finger_actuator_ids: tuple[int, int]
    gripper: Gripper
    cfg: SimConfig
    fixtures: tuple[Fixture, ...]
    driver: HandDriver


def compile_scene(layout: Layout, xml: str, masses_kg: list[float], gripper: Gripper, cfg: SimConfig,
                  fixtures: tuple[Fixture, ...], driver_of: Callable[[mujoco.MjModel], HandDriver]) -> SimScene:
    """Compile MJCF `xml` (objects "obj<i>", fingers "finger_left|right") into a SimScene whose driver
    `driver_of` makes from the compiled model."""
    model = mujoco.MjModel.from_xml_string(xml)
    B, G, J, A = (mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_GEOM, mujoco.mjtObj.mjOBJ_JOINT,
                  mujoco.mjtObj.mjOBJ_ACTUATOR)
    sides = ("left", "right")
    bodies = [mujoco.mj_name2id(model, B, f"obj{i}") for i in range(len(layout.objects))]
    fingers = tuple(mujoco.mj_name2id(model, G, f"finger_{s}") for s in sides)
    qadr = tuple(int(model.jnt_qposadr[mujoco.mj_name2id(model, J, f"finger_{s}")]) for s in sides)
    f_act = tuple(mujoco.mj_name2id(model, A, f"finger_{s}") for s in sides)
    return SimScene(layout, model, mujoco.MjData(model), bodies, masses_kg, fingers, qadr, f_act, gripper, cfg,
                    tuple(fixtures), driver_of(model))


def body_pose(scene: SimScene, body_id: int) -> np.ndarray:
    """T_world_from_body (4, 4) [m] now (an object's body frame is its model frame)."""
    T = np.eye(4)
    T[:3, :3] = np.array(scene.data.xmat[body_id]).reshape(3, 3)
    T[:3, 3] = scene.data.xpos[body_id]
    return T


def posed_vertices(scene: SimScene, index: int) -> np.ndarray:
    """Mesh vertices (V, 3) [m] of Layout.objects[index] at its current simulated pose."""
    model = scene.layout.objects[index].model
    assert model is not None
    return transform_points(body_pose(scene, scene.object_body_ids[index]), model.vertices_m)


def highest_top_m(scene: SimScene, skip: int | None = None) -> float:
    """The highest top [m] (world z) of the solid fixtures and the objects now, leaving out object `skip`."""
    tops = [f.top_m for f in scene.fixtures if f.solid]
    tops += [float(posed_vertices(scene, i)[:, 2].max()) for i in range(len(scene.object_body_ids)) if i != skip]
    return max(tops, default=0.0)
