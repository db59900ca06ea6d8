"""Inverse kinematics of the Panda arm (mink): the joint angles that put the grasp frame at a pose.

Differential IK iterated to convergence: a FrameTask on the "grasp" site (the TCP, SPEC grasp frame),
a light PostureTask towards the home pose (the arm has one redundant joint) and the joint limits,
each step a QP (daqp). A solution counts when the pose error is under POSITION_TOL_M and ROTATION_TOL_DEG.
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import numpy as np

POSITION_TOL_M = 0.005
ROTATION_TOL_DEG = 3.0
_STOP_POSITION_M = 2e-4  # iterate until this tight (well inside the acceptance thresholds)
_STOP_ROTATION_DEG = 0.1
_DT_S = 0.05  # integration step of the differential IK (mink velocity × dt)
_POSTURE_COST = 1e-3
_DAMPING = 1e-3


@dataclass(frozen=True)
class IkSolution:
    q: np.ndarray  # (7,) [rad]
    position_error_m: float
    rotation_error_deg: float
    iterations: int

    @property
    def converged(self) -> bool:
        return self.position_error_m < POSITION_TOL_M and self.rotation_error_deg < ROTATION_TOL_DEG


def pose_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """(distance [m], rotation angle [deg]) between two poses (4, 4)."""
    c = (np.trace(T_a[:3, :3].T @ T_b[:3, :3]) - 1) / 2
    return float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3])), float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


class ArmIk:
    """IK over an arm-only MjModel (qpos = the 7 joints) with a site "grasp"; reused across solves."""

    def __init__(self, model: object, q_posture: np.ndarray) -> None:
        self.model = model
        self._cfg = mink.Configuration(model)
        self._frame = mink.FrameTask("grasp", "site", position_cost=1.0, orientation_cost=1.0)
        self._posture = mink.PostureTask(model, cost=_POSTURE_COST)
        self.set_posture(q_posture)
        self._tasks = [self._frame, self._posture]
        self._limits = [mink.ConfigurationLimit(model)]

    def set_posture(self, q_posture: np.ndarray) -> None:
        """The joint angles (7,) [rad] the redundant joint is pulled towards."""
        self._posture.set_target(np.asarray(q_posture, float))

    def forward(self, q: np.ndarray) -> np.ndarray:
        """T_world_from_grasp (4, 4) [m] at joint angles q (7,)."""
        self._cfg.update(np.asarray(q, float))
        return self._cfg.get_transform_frame_to_world("grasp", "site").as_matrix()

    def solve(self, T_world_from_grasp: np.ndarray, q0: np.ndarray, max_iters: int = 300) -> IkSolution:
        """Joint angles that put the grasp frame at T_world_from_grasp (4, 4), iterated from q0 (7,)."""
        T = np.asarray(T_world_from_grasp, float)
        self._frame.set_target(mink.SE3.from_matrix(T))
        self._cfg.update(np.asarray(q0, float))
        for it in range(max_iters + 1):
            pos, rot = pose_error(self._cfg.get_transform_frame_to_world("grasp", "site").as_matrix(), T)
            if (pos < _STOP_POSITION_M and rot < _STOP_ROTATION_DEG) or it == max_iters:
                break
            v = mink.solve_ik(self._cfg, self._tasks, _DT_S, "daqp", damping=_DAMPING, limits=self._limits)
            self._cfg.integrate_inplace(v, _DT_S)
        return IkSolution(self._cfg.q.copy(), pos, rot, it)

