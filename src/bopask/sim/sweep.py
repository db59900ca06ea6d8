"""Dry runs of the floating hand and the object it carries, without physics, against the other objects.

A pick-and-place moves the hand through a polyline of positions with its orientation kept; the carried
object moves rigidly with it from the grasp on. `Sweep` places the hand (fingers at a given opening) and,
when carried, the object at poses along such a polyline in a scratch copy of the scene, runs MuJoCo's
collision detection only (kinematics, no dynamics) and reports whether any geom of the hand or the carried
object comes within a margin of another object's pieces. The table and fixtures are not checked (the
fingertips may graze the table; the set-down rests the object on it). The settled scene is untouched.
A pose is checked every `step_m` along each segment, so a miss of a thinner obstacle than that is possible;
the margin covers the gap between samples for step_m <= 2 × margin.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from bopask.sim.floating import FloatingHand
from bopask.sim.scene import SimScene

HAND_BODIES = ("hand", "finger_left", "finger_right")


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return q


class Sweep:
    """Collision queries of the floating hand (grasp frame pose) carrying Layout.objects[index] (or not)
    in the scene as it is now (settled), keeping `margin_m` [m] from every other object."""

    def __init__(self, scene: SimScene, index: int, margin_m: float = 0.01, step_m: float = 0.01) -> None:
        if not isinstance(scene.driver, FloatingHand):
            raise ValueError("Sweep drives the floating hand; an arm's motions are checked by arm_drive.motion_clear")
        self.scene, self.margin_m, self.step_m = scene, float(margin_m), float(step_m)
        # A copy of the model whose hand and carried-object geoms report contacts within the margin, with
        # the other objects only (contype/conaffinity bits), so that each query detects nothing else.
        self.model = copy.copy(scene.model)
        self.data = mujoco.MjData(self.model)
        self.data.qpos[:] = scene.data.qpos
        B = mujoco.mjtObj.mjOBJ_BODY
        self.hand_bodies = np.array([mujoco.mj_name2id(self.model, B, n) for n in HAND_BODIES])
        self.body = scene.object_body_ids[index]
        self.others = np.array(sorted(set(scene.object_body_ids) - {self.body}), int)
        mine = np.isin(self.model.geom_bodyid, np.append(self.hand_bodies, self.body))
        theirs = np.isin(self.model.geom_bodyid, self.others)
        self.model.geom_margin[mine] = self.margin_m
        self.model.geom_contype[:] = np.where(theirs, 1, 0)
        self.model.geom_conaffinity[:] = np.where(mine, 1, 0)
        self.obj_qpos_adr = int(self.model.jnt_qposadr[self.model.body_jntadr[self.body]])
        T = np.eye(4)
        T[:3, :3] = np.asarray(scene.data.xmat[self.body]).reshape(3, 3)
        T[:3, 3] = scene.data.xpos[self.body]
        self.T_world_from_obj_rest = T

    def _pose(self, T_world_from_hand: np.ndarray, half_opening_m: float, T_hand_from_obj: np.ndarray | None) -> None:
        d, s = self.data, self.scene
        a = s.driver.qpos_adr
        d.qpos[a:a + 3] = T_world_from_hand[:3, 3]
        d.qpos[a + 3:a + 7] = _quat_wxyz(T_world_from_hand[:3, :3])
        d.qpos[list(s.finger_qpos_adr)] = half_opening_m
        T_obj = self.T_world_from_obj_rest if T_hand_from_obj is None else T_world_from_hand @ T_hand_from_obj
        b = self.obj_qpos_adr
        d.qpos[b:b + 3] = T_obj[:3, 3]
        d.qpos[b + 3:b + 7] = _quat_wxyz(T_obj[:3, :3])

    def _near(self, carried: bool) -> tuple[set[int], set[int]]:
        """(other objects' bodies within the margin of the hand, ... of the carried object) at the pose set."""
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        n = d.ncon
        b = np.stack([m.geom_bodyid[d.contact.geom1[:n]], m.geom_bodyid[d.contact.geom2[:n]]], 1)
        out: tuple[set[int], set[int]] = (set(), set())
        for k, movers in enumerate((self.hand_bodies, [self.body] if carried else [])):
            for mine, other in ((0, 1), (1, 0)):
                hit = np.isin(b[:, mine], movers) & np.isin(b[:, other], self.others)
                out[k].update(b[hit, other].tolist())
        return out

    def clear(self, R_world_from_hand: np.ndarray, positions_world: np.ndarray, half_opening_m: float,
              T_world_from_grasp: np.ndarray | None = None) -> bool:
        """Whether the hand, oriented R_world_from_hand (3, 3) with each finger half_opening_m [m] from the
        grasp frame's origin, moving straight through positions_world (K, 3) [m] (checked every step_m),
        keeps the margin from every other object. With T_world_from_grasp (4, 4) the hand carries the
        object as grasped there (it moves with the hand): objects it touches at rest (a neighbour it leans
        on or stands against) may stay in touch until it has left them, as a lift slides it out."""
        pts = np.asarray(positions_world, float).reshape(-1, 3)
        T_hand_from_obj = None
        touching: set[int] = set()
        if T_world_from_grasp is not None:
            T_hand_from_obj = np.linalg.inv(T_world_from_grasp) @ self.T_world_from_obj_rest
            self._pose(T_world_from_grasp, half_opening_m, T_hand_from_obj)
            touching = self._near(True)[1]
        if len(pts) > 1:
            seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
            n = np.maximum(1, np.ceil(seg / self.step_m)).astype(int)
            pts = np.concatenate([pts[:1]] + [a + np.outer(np.arange(1, k + 1) / k, b - a)
                                              for a, b, k in zip(pts[:-1], pts[1:], n, strict=True)])
        T = np.eye(4)
        T[:3, :3] = R_world_from_hand
        for p in pts:
            T[:3, 3] = p
            self._pose(T, half_opening_m, T_hand_from_obj)
            by_hand, by_object = self._near(T_hand_from_obj is not None)
            touching &= by_object  # once left, a neighbour counts like any other
            if by_hand or by_object - touching:
                return False
        return True
