"""Driving the hand of a SimScene: poses, smooth straight-line moves, finger targets, contacts.

The floating hand follows its mocap target; a hand on an arm (scene.arm) is moved by the arm's
joint-space paths (`bopask.sim.arm_drive`), which raise arm_drive.Unreachable for a pose out of reach.
"""

from __future__ import annotations

import numpy as np

from bopask.sim.scene import SimScene


def reset(scene: SimScene) -> None:
    """Back to the initial state: objects as laid out, the hand parked above, fingers fully open."""
    import mujoco

    mujoco.mj_resetData(scene.model, scene.data)
    if scene.arm is not None:
        from bopask.sim import arm_drive

        arm_drive.reset(scene)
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
    """Place the hand and its target (grasp frame, (4, 4) [m]) at once, at rest. An arm instead
    reaches the pose over everything (see `arm_drive.reach`)."""
    import mujoco

    if scene.arm is not None:
        from bopask.sim import arm_drive

        arm_drive.reach(scene, T_world_from_hand)
        return

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(T_world_from_hand[:3, :3], dtype=float).ravel())
    d, a = scene.data, scene.hand_qpos_adr
    d.mocap_pos[scene.hand_mocap_id] = T_world_from_hand[:3, 3]
    d.mocap_quat[scene.hand_mocap_id] = q
    d.qpos[a:a + 3] = T_world_from_hand[:3, 3]
    d.qpos[a + 3:a + 7] = q
    d.qvel[scene.hand_dof_adr:scene.hand_dof_adr + 6] = 0.0
    mujoco.mj_forward(scene.model, d)


def hand_position(scene: SimScene) -> np.ndarray:
    """The hand target's (grasp frame's) origin (3,) [m] in the world."""
    if scene.arm is not None:
        return scene.arm.T_target[:3, 3].copy()
    return np.array(scene.data.mocap_pos[scene.hand_mocap_id])


def step(scene: SimScene, duration_s: float) -> None:
    """Advance the physics by duration_s [s] with the hand held still."""
    import mujoco

    for _ in range(max(1, round(duration_s / scene.cfg.timestep_s))):
        mujoco.mj_step(scene.model, scene.data)


def follow(scene: SimScene, positions_world: np.ndarray) -> None:
    """Move the hand origin through positions_world (S, 3) [m], one physics step each (orientation kept)."""
    import mujoco

    if scene.arm is not None:
        from bopask.sim import arm_drive

        arm_drive.follow(scene, positions_world)
        return

    for p in positions_world:
        scene.data.mocap_pos[scene.hand_mocap_id] = p
        mujoco.mj_step(scene.model, scene.data)


def along_polyline(points_world: np.ndarray, duration_s: float, dt_s: float) -> np.ndarray:
    """Positions (S, 3) [m] along the polyline points_world (K, 3), one per dt_s [s], with a cosine
    speed profile over its arc length (zero speed at both ends), arriving after duration_s [s]."""
    pts = np.asarray(points_world, float)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    t = np.linspace(0.0, 1.0, max(2, round(duration_s / dt_s)) + 1)[1:]
    s = arc[-1] * (1 - np.cos(np.pi * t)) / 2
    if arc[-1] <= 0:
        return np.repeat(pts[-1:], len(t), axis=0)
    return np.stack([np.interp(s, arc, pts[:, k]) for k in range(3)], axis=1)


def move_to(scene: SimScene, p_to: np.ndarray, duration_s: float) -> None:
    """Straight, smooth move of the hand origin to p_to (3,) [m] over duration_s [s]."""
    follow(scene, along_polyline(np.stack([hand_position(scene), p_to]), duration_s, scene.cfg.timestep_s))


def move_along(scene: SimScene, points_world: np.ndarray, speed_m_s: float, min_duration_s: float = 0.2) -> None:
    """Move the hand origin from where it is along points_world (K, 3) [m] at about speed_m_s [m/s]."""
    pts = np.concatenate([hand_position(scene)[None], np.asarray(points_world, float)])
    length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    # The cosine profile peaks at π/2 × the mean speed: stretch the time so that the peak is speed_m_s.
    duration = max(min_duration_s, np.pi / 2 * length / speed_m_s)
    follow(scene, along_polyline(pts, duration, scene.cfg.timestep_s))


def touching(scene: SimScene, body_id: int) -> set[int]:
    """Ids of the geoms in contact with any geom of body body_id now."""
    n = scene.data.ncon
    g1, g2 = scene.data.contact.geom1[:n], scene.data.contact.geom2[:n]
    b1, b2 = scene.model.geom_bodyid[g1], scene.model.geom_bodyid[g2]
    return set(g2[(b1 == body_id) & (b2 != body_id)].tolist()) | set(g1[(b2 == body_id) & (b1 != body_id)].tolist())


def body_pose(scene: SimScene, body_id: int) -> np.ndarray:
    """T_world_from_body (4, 4) [m] now (an object's body frame is its model frame)."""
    T = np.eye(4)
    T[:3, :3] = np.array(scene.data.xmat[body_id]).reshape(3, 3)
    T[:3, 3] = scene.data.xpos[body_id]
    return T
