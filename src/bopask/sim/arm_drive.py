"""Driving the hand of an arm scene: the floating hand's motions as joint-space paths found by IK.

`bopask.sim.hand` delegates here when the scene has an arm, so that the grasp trial and the
pick-and-place run unchanged. A Cartesian motion (S hand positions, one per physics step, orientation
kept) is solved by IK every KEY_STEPS steps, each solve started from the previous one, and the joint
targets are interpolated linearly in between; a pose whose IK does not converge raises Unreachable.
Reaching a new pose (the pre-grasp) goes up to a clearance height, across in joint space, then down.
"""

from __future__ import annotations

import numpy as np

from bopask.sim.ik import IkSolution
from bopask.sim.scene import SimScene

KEY_STEPS = 10  # physics steps between IK keyframes (20 ms at the default 2 ms step)
REACH_CLEARANCE_M = 0.08  # the hand crosses over to a new pose this high above every object top
JOINT_SPEED_RAD_S = 1.0  # peak joint speed of a joint-space move
IK_RESTARTS = 8  # random starts (seed 0) for a pose the current joint angles do not lead to
_FLIP_Z = np.diag([-1.0, -1.0, 1.0, 1.0])  # a parallel-jaw grasp turned 180° about its approach is the same grasp


class Unreachable(Exception):
    """The arm cannot put the hand at a pose (IK did not converge within the tolerances)."""


def reset(scene: SimScene) -> None:
    """Arm joints and their targets at home (after mj_resetData)."""
    rig = scene.arm
    scene.data.qpos[rig.qpos_adr] = rig.q_home
    scene.data.ctrl[rig.actuator_ids] = rig.q_home
    rig.T_target = rig.ik.forward(rig.q_home)


def _solve(scene: SimScene, T: np.ndarray, q0: np.ndarray) -> IkSolution:
    sol = scene.arm.ik.solve(T, q0)
    if not sol.converged:
        raise Unreachable(f"IK error {sol.position_error_m * 1000:.1f} mm, {sol.rotation_error_deg:.1f}°")
    return sol


def _play(scene: SimScene, q_keys: np.ndarray, steps_per_key: np.ndarray) -> None:
    """Step the physics while the joint targets move linearly from the current ones through q_keys (K, 7),
    steps_per_key[k] physics steps to reach key k."""
    import mujoco

    rig, d = scene.arm, scene.data
    q_prev = rig.q_command(d)
    for q, n in zip(q_keys, steps_per_key, strict=True):
        d.ctrl[rig.velocity_actuator_ids] = (q - q_prev) / (n * scene.cfg.timestep_s)
        for s in range(1, int(n) + 1):
            d.ctrl[rig.actuator_ids] = q_prev + (q - q_prev) * (s / n)
            mujoco.mj_step(scene.model, d)
        q_prev = q
    d.ctrl[rig.velocity_actuator_ids] = 0.0  # hold still


def follow(scene: SimScene, positions_world: np.ndarray) -> None:
    """Move the hand origin through positions_world (S, 3) [m], one physics step each, orientation kept."""
    rig = scene.arm
    pts = np.asarray(positions_world, float)
    if not len(pts):
        return
    ends = np.unique(np.append(np.arange(KEY_STEPS - 1, len(pts), KEY_STEPS), len(pts) - 1))
    q = rig.q_command(scene.data)
    T = rig.T_target.copy()
    q_keys = []
    for i in ends:
        T[:3, 3] = pts[i]
        q = _solve(scene, T, q).q
        q_keys.append(q)
    _play(scene, np.array(q_keys), np.diff(np.concatenate([[-1], ends])))
    rig.T_target = T


def _joint_move(scene: SimScene, q_goal: np.ndarray, T_goal: np.ndarray) -> None:
    """Joint-space move to q_goal (7,) with a cosine profile peaking at JOINT_SPEED_RAD_S."""
    rig, dt = scene.arm, scene.cfg.timestep_s
    q0 = rig.q_command(scene.data)
    duration = max(0.2, np.pi / 2 * float(np.abs(q_goal - q0).max()) / JOINT_SPEED_RAD_S)
    n = max(1, round(duration / dt))
    s = (1 - np.cos(np.pi * np.arange(1, n + 1) / n)) / 2
    _play(scene, q0 + s[:, None] * (q_goal - q0), np.ones(n, int))
    rig.T_target = T_goal.copy()


def _top_m(scene: SimScene) -> float:
    from bopask.sim.place import posed_vertices

    tops = [f.top_m for f in scene.fixtures if f.solid]
    tops += [float(posed_vertices(scene, i)[:, 2].max()) for i in range(len(scene.object_body_ids))]
    return max(tops, default=0.0)


def _line(scene: SimScene, p_from: np.ndarray, p_to: np.ndarray) -> None:
    """Straight move of the hand origin at about cfg.carry_speed_m_s (as `hand.move_along`)."""
    from bopask.sim.hand import along_polyline

    length = float(np.linalg.norm(np.asarray(p_to) - p_from))
    duration = max(0.2, np.pi / 2 * length / scene.cfg.carry_speed_m_s)
    follow(scene, along_polyline(np.stack([p_from, p_to]), duration, scene.cfg.timestep_s))


def reach(scene: SimScene, T_world_from_hand: np.ndarray) -> None:
    """Bring the hand to T_world_from_hand (4, 4) (grasp frame; or the same grasp turned 180° about its
    approach, whichever the arm reaches with less joint motion): up to REACH_CLEARANCE_M above every
    object, across in joint space, down in a straight line. Raises Unreachable."""
    rig = scene.arm
    safe_z = _top_m(scene) + REACH_CLEARANCE_M
    p_now = rig.T_target[:3, 3]
    if p_now[2] < safe_z:
        _line(scene, p_now, np.array([*p_now[:2], safe_z]))
    q_now = rig.q_command(scene.data)
    lo, hi = rig.ik.model.jnt_range.T
    starts = np.concatenate([q_now[None], np.random.default_rng(0).uniform(lo, hi, (IK_RESTARTS, len(q_now)))])
    options = []
    for q0 in starts:  # the current angles first; the random starts only when they fail
        for T in (np.asarray(T_world_from_hand, float), T_world_from_hand @ _FLIP_Z):
            sol = rig.ik.solve(T, q0)
            if sol.converged:
                options.append((float(np.abs(sol.q - q_now).sum()), T, sol.q))
        if options:
            break
    if not options:
        raise Unreachable("no IK solution for the pose")
    _, T, q_at = min(options, key=lambda o: o[0])
    T_above = T.copy()
    T_above[2, 3] = max(T[2, 3], safe_z)
    q_above = _solve(scene, T_above, q_at).q
    _joint_move(scene, q_above, T_above)
    if T_above[2, 3] > T[2, 3]:
        _line(scene, T_above[:3, 3], T[:3, 3])
