"""The driver of a hand on a Panda arm: the floating hand's motions as joint-space paths found by IK.

A Cartesian motion (S hand positions, one per physics step, orientation kept) is solved by IK every
KEY_STEPS steps, each solve started from the previous one, and the joint targets are interpolated
linearly in between; a pose whose IK does not converge raises Unreachable. Reaching a new pose (the
pre-grasp) goes up to a clearance height, across in joint space, then down. `motion_clear` dry-runs
such a motion (IK only, no physics) and checks the arm against the scene, so that a pick-and-place can
choose a grasp and posture with which the links hit nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from bopask.sim.ik import ArmIk, IkSolution
from bopask.sim.komo import KomoIk
from bopask.sim.motion import along_polyline, cosine_duration_s, cosine_ease
from bopask.sim.panda import POSTURES
from bopask.sim.scene import HandDriver, SimScene, Unreachable, highest_top_m

KEY_STEPS = 10  # physics steps between IK keyframes (20 ms at the default 2 ms step)
REACH_CLEARANCE_M = 0.08  # the hand crosses over to a new pose this high above every object top
JOINT_SPEED_RAD_S = 1.0  # peak joint speed of a joint-space move
IK_RESTARTS = 8  # random starts (seed 0) for a pose the current joint angles do not lead to
CHECK_STEP_M = 0.02  # a dry run checks the arm this often along a straight move
CHECK_SWING_RAD = 0.05  # ... and a joint-space move every this much of its largest joint's turn
_FLIP_Z = np.diag([-1.0, -1.0, 1.0, 1.0])  # a parallel-jaw grasp turned 180° about its approach is the same grasp


@dataclass
class ArmDriver(HandDriver):
    """The arm of a SimScene: where its joints sit in the scene model, its IK, and the pose last
    commanded to the hand (`T_target`, grasp frame, mutated as the hand is driven)."""

    ik: ArmIk | KomoIk  # over the arm-only model
    qpos_adr: np.ndarray  # (7,) in the scene's qpos
    actuator_ids: np.ndarray  # (7,) position actuators in the scene's ctrl
    velocity_actuator_ids: np.ndarray  # (7,) velocity actuators
    q_home: np.ndarray  # (7,) [rad]
    T_world_from_base: np.ndarray  # (4, 4)
    T_target: np.ndarray  # (4, 4) [m]
    postures = POSTURES

    @property
    def posture(self) -> np.ndarray:
        return self.q_home

    def set_posture(self, q: np.ndarray) -> None:
        """Park the arm in q (7,) [rad] from the next reset on, and pull the IK's redundancy towards it."""
        self.q_home = np.asarray(q, float).copy()
        self.ik.set_posture(self.q_home)

    def q_command(self, data: mujoco.MjData) -> np.ndarray:
        """The joint targets (7,) [rad] the actuators hold now."""
        return np.array(data.ctrl[self.actuator_ids])

    def reset(self, scene: SimScene) -> None:
        """Arm joints and their targets at home."""
        scene.data.qpos[self.qpos_adr] = self.q_home
        scene.data.ctrl[self.actuator_ids] = self.q_home
        self.T_target = self.ik.forward(self.q_home)

    def position(self, scene: SimScene) -> np.ndarray:
        return self.T_target[:3, 3].copy()

    def _solve(self, T: np.ndarray, q0: np.ndarray) -> IkSolution:
        sol = self.ik.solve(T, q0)
        if not sol.converged:
            raise Unreachable(f"IK error {sol.position_error_m * 1000:.1f} mm, {sol.rotation_error_deg:.1f}°")
        return sol

    def _play(self, scene: SimScene, q_keys: np.ndarray, steps_per_key: np.ndarray) -> None:
        """Step the physics while the joint targets move linearly from the current ones through q_keys
        (K, 7), steps_per_key[k] physics steps to reach key k."""
        d = scene.data
        q_prev = self.q_command(d)
        for q, n in zip(q_keys, steps_per_key, strict=True):
            d.ctrl[self.velocity_actuator_ids] = (q - q_prev) / (n * scene.cfg.timestep_s)
            for s in range(1, int(n) + 1):
                d.ctrl[self.actuator_ids] = q_prev + (q - q_prev) * (s / n)
                mujoco.mj_step(scene.model, d)
            q_prev = q
        d.ctrl[self.velocity_actuator_ids] = 0.0  # hold still

    def follow(self, scene: SimScene, positions_world: np.ndarray) -> None:
        """Move the hand origin through positions_world (S, 3) [m], IK every KEY_STEPS steps."""
        pts = np.asarray(positions_world, float)
        if not len(pts):
            return
        ends = np.unique(np.append(np.arange(KEY_STEPS - 1, len(pts), KEY_STEPS), len(pts) - 1))
        q = self.q_command(scene.data)
        T = self.T_target.copy()
        q_keys = []
        for i in ends:
            T[:3, 3] = pts[i]
            q = self._solve(T, q).q
            q_keys.append(q)
        self._play(scene, np.array(q_keys), np.diff(np.concatenate([[-1], ends])))
        self.T_target = T

    def _joint_move(self, scene: SimScene, q_goal: np.ndarray, T_goal: np.ndarray) -> None:
        """Joint-space move to q_goal (7,) with a cosine profile peaking at JOINT_SPEED_RAD_S."""
        q0 = self.q_command(scene.data)
        duration = cosine_duration_s(float(np.abs(q_goal - q0).max()), JOINT_SPEED_RAD_S)
        n = max(1, round(duration / scene.cfg.timestep_s))
        s = cosine_ease(np.pi * np.arange(1, n + 1) / n)
        self._play(scene, q0 + s[:, None] * (q_goal - q0), np.ones(n, int))
        self.T_target = T_goal.copy()

    def _line(self, scene: SimScene, p_from: np.ndarray, p_to: np.ndarray) -> None:
        """Straight move of the hand origin at about cfg.carry_speed_m_s (as `hand.move_along`)."""
        duration = cosine_duration_s(float(np.linalg.norm(np.asarray(p_to) - p_from)), scene.cfg.carry_speed_m_s)
        self.follow(scene, along_polyline(np.stack([p_from, p_to]), duration, scene.cfg.timestep_s))

    def reach_solution(self, scene: SimScene, T_world_from_hand: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(T (4, 4), q (7,)) that `set_pose` goes to for T_world_from_hand: the pose or the same grasp
        turned 180° about its approach, whichever IK reaches with less joint motion from the current
        targets (random starts only when these fail). Raises Unreachable."""
        q_now = self.q_command(scene.data)
        lo, hi = self.ik.model.jnt_range.T
        starts = np.concatenate([q_now[None], np.random.default_rng(0).uniform(lo, hi, (IK_RESTARTS, len(q_now)))])
        options = []
        for q0 in starts:  # the current angles first; the random starts only when they fail
            for T in (np.asarray(T_world_from_hand, float), T_world_from_hand @ _FLIP_Z):
                sol = self.ik.solve(T, q0)
                if sol.converged:
                    options.append((float(np.abs(sol.q - q_now).sum()), T, sol.q))
            if options:
                break
        if not options:
            raise Unreachable("no IK solution for the pose")
        _, T, q_at = min(options, key=lambda o: o[0])
        return T, q_at

    def _above(self, scene: SimScene, T: np.ndarray, q_at: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The pose T raised to the crossing height and its joint angles (from q_at)."""
        T_above = T.copy()
        T_above[2, 3] = max(T[2, 3], highest_top_m(scene) + REACH_CLEARANCE_M)
        return T_above, self._solve(T_above, q_at).q

    def set_pose(self, scene: SimScene, T_world_from_hand: np.ndarray) -> None:
        """Bring the hand to T_world_from_hand (4, 4) (grasp frame; or turned, see `reach_solution`): up
        to REACH_CLEARANCE_M above every object, across in joint space, down in a straight line. Raises
        Unreachable."""
        safe_z = highest_top_m(scene) + REACH_CLEARANCE_M
        p_now = self.T_target[:3, 3]
        if p_now[2] < safe_z:
            self._line(scene, p_now, np.array([*p_now[:2], safe_z]))
        T, q_at = self.reach_solution(scene, T_world_from_hand)
        T_above, q_above = self._above(scene, T, q_at)
        self._joint_move(scene, q_above, T_above)
        if T_above[2, 3] > T[2, 3]:
            self._line(scene, T_above[:3, 3], T[:3, 3])

    def links_clear(self, scene: SimScene, data: mujoco.MjData, q: np.ndarray, skip_body: int,
                    finger_m: float | None = None) -> bool:
        """Whether the arm at joint angles q (7,) touches nothing but body skip_body, the objects where
        `scene.data` has them: its links (the base excluded) neither the table nor an object, its hand
        no object (fingertips may graze the table, as the floating hand's); `data`: a scratch MjData;
        finger_m: each finger's opening [m] (default: as in scene.data)."""
        m = scene.model
        data.qpos[:] = scene.data.qpos
        data.qpos[self.qpos_adr] = q
        if finger_m is not None:
            data.qpos[list(scene.finger_qpos_adr)] = finger_m
        mujoco.mj_forward(m, data)
        B = mujoco.mjtObj.mjOBJ_BODY
        links = {mujoco.mj_name2id(m, B, f"panda_link{k}") for k in range(1, len(q) + 1)}
        hand = {mujoco.mj_name2id(m, B, n) for n in ("hand", "finger_left", "finger_right")}
        n = data.ncon
        for a, b in zip(m.geom_bodyid[data.contact.geom1[:n]], m.geom_bodyid[data.contact.geom2[:n]], strict=True):
            for mine, other in ((a, b), (b, a)):
                if other == skip_body or other in links or other in hand:
                    continue
                if mine in links or (mine in hand and other != 0):
                    return False
        return True

    def motion_clear(self, scene: SimScene, T_world_from_hand: np.ndarray, positions_world: np.ndarray,
                     skip_body: int, finger_m: float | None = None) -> bool:
        """Dry run, without physics, of `set_pose` to T_world_from_hand (4, 4) and then straight moves
        through positions_world (K, 3) [m] with the orientation kept: True when IK follows every
        CHECK_STEP_M and the arm then touches nothing but body skip_body (the carried object), its
        fingers open finger_m [m] each; see `links_clear`."""
        data = mujoco.MjData(scene.model)
        try:
            T, q = self.reach_solution(scene, T_world_from_hand)
            T_above, q_above = self._above(scene, T, q)
        except Unreachable:
            return False
        q_now = self.q_command(scene.data)
        n_swing = 1 + int(np.ceil(float(np.abs(q_above - q_now).max()) / CHECK_SWING_RAD))
        swing = [q_now + s * (q_above - q_now) for s in np.linspace(0.0, 1.0, n_swing + 1)]
        if not all(self.links_clear(scene, data, qs, skip_body, finger_m) for qs in swing):
            return False
        pts = np.concatenate([T_above[:3, 3][None], T[:3, 3][None], np.asarray(positions_world, float)])
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        Tk, q = T_above.copy(), q_above
        for a, b, n in zip(pts[:-1], pts[1:], np.maximum(1, np.ceil(seg / CHECK_STEP_M)).astype(int), strict=True):
            for s in np.arange(1, n + 1) / n:
                Tk[:3, 3] = a + s * (b - a)
                sol = self.ik.solve(Tk, q)
                if not sol.converged or not self.links_clear(scene, data, sol.q, skip_body, finger_m):
                    return False
                q = sol.q
        return True
