"""IK by KOMO (the RAI `robotic` package, as the shopping robot used) for the simulated Panda arm.

KOMO optimises the joint angles of RAI's own Panda model (robotic's panda.g, the same kinematics and
joint order) to put its "gripper" frame at the target; the constant offset between that frame and
the grasp frame of `bopask.sim.arm` is measured once by forward kinematics of both models at the home
pose. Every solution is checked on the MuJoCo model (`ArmIk.forward`), so the acceptance thresholds
of `bopask.sim.ik` hold whatever the two models differ by.
"""

from __future__ import annotations

import importlib.util

import numpy as np

from bopask.geometry import invert_T, make_T
from bopask.sim.ik import ArmIk, IkSolution, pose_error

_WEIGHT = 1e1
_REGULARISE = 1e-1  # pull towards the start angles: the arm has one redundant joint


def komo_available() -> bool:
    return importlib.util.find_spec("robotic") is not None


class KomoIk:
    """Same interface as ArmIk (`model`, `forward`, `solve`), solving with KOMO."""

    def __init__(self, fk: ArmIk, T_world_from_base: np.ndarray, q_home: np.ndarray) -> None:
        import robotic as ry  # optional even with the sim extra: only --arm komo needs it (see komo_available)

        self.model = fk.model
        self._fk = fk
        self._ry = ry
        self._C = ry.Config()
        self._C.addFile(ry.raiPath("panda/panda.g"))
        self._T_world_from_base = np.asarray(T_world_from_base, float)
        self.T_gripper_from_grasp = invert_T(self.gripper_pose(q_home)) @ invert_T(self._T_world_from_base) \
            @ fk.forward(q_home)

    def gripper_pose(self, q: np.ndarray) -> np.ndarray:
        """T_base_from_gripper (4, 4) of RAI's model at joint angles q (7,)."""
        self._C.setJointState(np.asarray(q, float))
        f = self._C.getFrame("gripper")
        return make_T(f.getRotationMatrix(), f.getPosition())

    def forward(self, q: np.ndarray) -> np.ndarray:
        return self._fk.forward(q)

    def set_posture(self, q_posture: np.ndarray) -> None:
        """No effect on KOMO, which is pulled towards its start angles (kept for ArmIk's interface)."""
        self._fk.set_posture(q_posture)

    def solve(self, T_world_from_grasp: np.ndarray, q0: np.ndarray, max_iters: int = 0) -> IkSolution:
        """Joint angles (7,) putting the grasp frame at T_world_from_grasp (4, 4), KOMO started from q0."""
        ry = self._ry
        T = np.asarray(T_world_from_grasp, float)
        T_g = invert_T(self._T_world_from_base) @ T @ invert_T(self.T_gripper_from_grasp)
        self._C.setJointState(np.asarray(q0, float))
        komo = ry.KOMO(self._C, 1, 1, 0, False)
        komo.addControlObjective([], 0, _REGULARISE)
        komo.addObjective([], ry.FS.jointLimits, [], ry.OT.ineq, [_WEIGHT])
        komo.addObjective([], ry.FS.position, ["gripper"], ry.OT.eq, [_WEIGHT], T_g[:3, 3])
        komo.addObjective([], ry.FS.vectorZ, ["gripper"], ry.OT.eq, [_WEIGHT], T_g[:3, 2])
        komo.addObjective([], ry.FS.vectorX, ["gripper"], ry.OT.eq, [_WEIGHT], T_g[:3, 0])
        ry.NLP_Solver(komo.nlp(), verbose=0).solve()
        q = np.asarray(komo.getPath()[0], float)
        pos, rot = pose_error(self._fk.forward(q), T)
        return IkSolution(q, pos, rot, 1)
