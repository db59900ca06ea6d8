"""Driving the hand of a SimScene: poses, smooth straight-line moves, finger targets, contacts.

Poses and motions go through the scene's driver (`SimScene.driver`, chosen when the scene was built):
a floating hand follows its mocap target, a hand on an arm the arm's joint-space paths, which raise
`bopask.sim.scene.Unreachable` for a pose out of reach.
"""

from __future__ import annotations

import mujoco
import numpy as np

from bopask.sim.motion import MIN_MOVE_S, along_polyline, cosine_duration_s
from bopask.sim.scene import SimScene


def reset(scene: SimScene) -> None:
    """Back to the initial state: objects as laid out, the hand parked, fingers fully open."""
    mujoco.mj_resetData(scene.model, scene.data)
    scene.driver.reset(scene)
    open_fingers(scene, scene.gripper.max_width_m / 2, teleport=True)
    mujoco.mj_forward(scene.model, scene.data)


def open_fingers(scene: SimScene, half_width_m: float, teleport: bool = False) -> None:
    """Target each finger's inner face at ±half_width_m from the grasp frame's origin [m]."""
    half = float(np.clip(half_width_m, 0.0, scene.gripper.max_width_m / 2))
    scene.data.ctrl[list(scene.finger_actuator_ids)] = half
    if teleport:
        for adr in scene.finger_qpos_adr:
            scene.data.qpos[adr] = half


def close_fingers(scene: SimScene) -> None:
    """Target the fully closed position: the force limit then presses with cfg.grip_force_n per finger."""
    scene.data.ctrl[list(scene.finger_actuator_ids)] = 0.0


def set_hand_pose(scene: SimScene, T_world_from_hand: np.ndarray) -> None:
    """Bring the hand (grasp frame, (4, 4) [m]) to a pose, at rest: a floating hand at once, an arm
    over everything (see `ArmDriver.set_pose`)."""
    scene.driver.set_pose(scene, T_world_from_hand)


def hand_position(scene: SimScene) -> np.ndarray:
    """The hand target's (grasp frame's) origin (3,) [m] in the world."""
    return scene.driver.position(scene)


def step(scene: SimScene, duration_s: float) -> None:
    """Advance the physics by duration_s [s] with the hand held still."""
    for _ in range(max(1, round(duration_s / scene.cfg.timestep_s))):
        mujoco.mj_step(scene.model, scene.data)


def follow(scene: SimScene, positions_world: np.ndarray) -> None:
    """Move the hand origin through positions_world (S, 3) [m], one physics step each (orientation kept)."""
    scene.driver.follow(scene, positions_world)


def move_to(scene: SimScene, p_to: np.ndarray, duration_s: float) -> None:
    """Straight, smooth move of the hand origin to p_to (3,) [m] over duration_s [s]."""
    follow(scene, along_polyline(np.stack([hand_position(scene), p_to]), duration_s, scene.cfg.timestep_s))


def move_along(scene: SimScene, points_world: np.ndarray, speed_m_s: float,
               min_duration_s: float = MIN_MOVE_S) -> None:
    """Move the hand origin from where it is along points_world (K, 3) [m] at about speed_m_s [m/s]."""
    pts = np.concatenate([hand_position(scene)[None], np.asarray(points_world, float)])
    length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    follow(scene, along_polyline(pts, cosine_duration_s(length, speed_m_s, min_duration_s), scene.cfg.timestep_s))


def touching(scene: SimScene, body_id: int) -> set[int]:
    """Ids of the geoms in contact with any geom of body body_id now."""
    n = scene.data.ncon
    g1, g2 = scene.data.contact.geom1[:n], scene.data.contact.geom2[:n]
    b1, b2 = scene.model.geom_bodyid[g1], scene.model.geom_bodyid[g2]
    return set(g2[(b1 == body_id) & (b2 != body_id)].tolist()) | set(g1[(b2 == body_id) & (b1 != body_id)].tolist())
