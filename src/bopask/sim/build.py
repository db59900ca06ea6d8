"""Build a Layout's MuJoCo scene with the hand driver that cfg.arm names, chosen here once."""

from __future__ import annotations

from bopask.grasp.gripper import FRANKA_HAND, Gripper
from bopask.scene import Layout
from bopask.sim.arm import build_arm_scene
from bopask.sim.config import SimConfig
from bopask.sim.floating import build_floating_scene
from bopask.sim.mjcf import Fixture
from bopask.sim.scene import SimScene


def build_scene(layout: Layout, gripper: Gripper = FRANKA_HAND, cfg: SimConfig | None = None,
                fixtures: tuple[Fixture, ...] = ()) -> SimScene:
    """Compile the layout's scene (table, static `fixtures`, objects) with the hand floating (cfg.arm
    "none", `bopask.sim.floating`) or on a Panda arm whose joint paths IK method cfg.arm finds
    (`bopask.sim.arm`). Raises InputError when that arm is unavailable."""
    cfg = cfg or SimConfig()
    build = build_floating_scene if cfg.arm == "none" else build_arm_scene
    return build(layout, gripper, cfg, tuple(fixtures))
