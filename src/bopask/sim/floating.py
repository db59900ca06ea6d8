"""The floating hand: a free body welded to a mocap target, parked above the scene.

The hand is welded rather than a mocap body itself because a teleported mocap body has no velocity,
so its contacts would carry no friction. It reaches any pose at once: `set_pose` teleports hand and
target together, `follow` moves the target one physics step per position.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from bopask.grasp.gripper import FRANKA_HAND, Gripper
from bopask.scene import Layout
from bopask.sim.config import SimConfig
from bopask.sim.mjcf import FINGER_EXCLUDE, Fixture, finger_actuators_xml, hand_contents_xml, mjcf, world_xml
from bopask.sim.scene import HandDriver, SimScene, compile_scene

_PARK_Z_M = 1.5  # the hand waits this high above the table, out of reach of every object
_WELD_SOLREF = "0.004 1"  # stiff: the hand tracks its target within a millimetre


@dataclass
class FloatingHand(HandDriver):
    """The driver of a floating hand: its mocap target and free joint in the scene model."""

    mocap_id: int
    qpos_adr: int  # the hand's free joint: position (3) then quaternion (4)
    dof_adr: int

    def reset(self, scene: SimScene) -> None:
        """Nothing to do: mj_resetData parks the target and the hand."""

    def set_pose(self, scene: SimScene, T_world_from_hand: np.ndarray) -> None:
        """Teleport the hand and its target to T_world_from_hand (4, 4) [m], at rest."""
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, np.ascontiguousarray(T_world_from_hand[:3, :3], dtype=float).ravel())
        d, a = scene.data, self.qpos_adr
        d.mocap_pos[self.mocap_id] = T_world_from_hand[:3, 3]
        d.mocap_quat[self.mocap_id] = q
        d.qpos[a:a + 3] = T_world_from_hand[:3, 3]
        d.qpos[a + 3:a + 7] = q
        d.qvel[self.dof_adr:self.dof_adr + 6] = 0.0
        mujoco.mj_forward(scene.model, d)

    def position(self, scene: SimScene) -> np.ndarray:
        return np.array(scene.data.mocap_pos[self.mocap_id])

    def follow(self, scene: SimScene, positions_world: np.ndarray) -> None:
        for p in positions_world:
            scene.data.mocap_pos[self.mocap_id] = p
            mujoco.mj_step(scene.model, scene.data)


def _hand_xml(g: Gripper, cfg: SimConfig) -> str:
    return (f'<body name="hand_target" mocap="true" pos="0 0 {_PARK_Z_M}"/>'
            f'<body name="hand" pos="0 0 {_PARK_Z_M}" gravcomp="1"><freejoint name="hand"/>'
            f'{hand_contents_xml(g, cfg)}</body>')


def scene_xml(layout: Layout, gripper: Gripper = FRANKA_HAND, cfg: SimConfig | None = None,
              fixtures: tuple[Fixture, ...] = ()) -> tuple[str, list[float]]:
    """MJCF text of the layout's scene with the floating hand (and static `fixtures`) and the object
    masses [kg] (Layout.objects order)."""
    cfg = cfg or SimConfig()
    w = world_xml(layout, cfg, fixtures)
    extra = (f'{FINGER_EXCLUDE}<equality><weld body1="hand_target" body2="hand" relpose="0 0 0 1 0 0 0" '
             f'solref="{_WELD_SOLREF}"/></equality>')
    return mjcf(layout.key, cfg, w.assets, w.bodies + _hand_xml(gripper, cfg), finger_actuators_xml(cfg), extra), \
        w.masses_kg


def _driver_of(model: mujoco.MjModel) -> FloatingHand:
    B, J = mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_JOINT
    joint = mujoco.mj_name2id(model, J, "hand")
    return FloatingHand(int(model.body_mocapid[mujoco.mj_name2id(model, B, "hand_target")]),
                        int(model.jnt_qposadr[joint]), int(model.jnt_dofadr[joint]))


def build_floating_scene(layout: Layout, gripper: Gripper, cfg: SimConfig, fixtures: tuple[Fixture, ...]) -> SimScene:
    """Compile the layout's scene with the floating hand (see `scene_xml`)."""
    xml, masses = scene_xml(layout, gripper, cfg, fixtures)
    return compile_scene(layout, xml, masses, gripper, cfg, fixtures, _driver_of)
