"""Pick and place: grasp an object, carry it along a planned 3D path, release it above the goal.

The path (bopask.plan) is a collision-free line for a point: the carried object's bottom centre
follows it, so that the object hangs no lower than the planned height.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bopask.geometry import transform_points
from bopask.grasp.types import Grasp
from bopask.sim import hand
from bopask.sim.arm_drive import Unreachable
from bopask.sim.scene import SimScene
from bopask.sim.trial import grasp_and_lift, held, settle


@dataclass(frozen=True)
class PlaceTrial:
    """Outcome of one pick-and-place. `success`: the object rests within cfg.place_tolerance_m (in xy)
    of the goal and no other object was knocked over."""

    success: bool
    grasped: bool  # both fingers on the object when the carry began
    error_m: float  # xy distance of the object's centre from the goal at the end [m]
    knocked: tuple[int, ...]  # Layout indices of other objects tilted or shifted past the limits
    reachable: bool = True  # False: an arm could not follow the motion (IK failed) and stopped there


def posed_vertices(scene: SimScene, index: int) -> np.ndarray:
    """Mesh vertices (V, 3) [m] of Layout.objects[index] at its current simulated pose."""
    model = scene.layout.objects[index].model
    assert model is not None
    return transform_points(hand.body_pose(scene, scene.object_body_ids[index]), model.vertices_m)


def support_height_m(scene: SimScene, goal_xy: np.ndarray, skip: int) -> float:
    """Top z [m] of whatever lies under goal_xy (2,) (objects other than `skip`, solid fixtures, else the
    table at 0)."""
    top = max([0.0] + [f.top_m for f in scene.fixtures if f.solid and f.contains_xy(goal_xy)])
    for i in range(len(scene.object_body_ids)):
        if i == skip:
            continue
        v = posed_vertices(scene, i)
        if np.all(goal_xy >= v[:, :2].min(0)) and np.all(goal_xy <= v[:, :2].max(0)):
            top = max(top, float(v[:, 2].max()))
    return top


def _tilt_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle [deg] of the rotation between two orientations (3, 3)."""
    c = (np.trace(R_a.T @ R_b) - 1) / 2
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def knocked_over(scene: SimScene, rest: list[np.ndarray], skip: int) -> tuple[int, ...]:
    """Indices of objects (other than `skip`) turned or moved past the limits since `rest` (T (4, 4) each)."""
    cfg, out = scene.cfg, []
    for i, T0 in enumerate(rest):
        if i == skip:
            continue
        T = hand.body_pose(scene, scene.object_body_ids[i])
        if (_tilt_deg(T0[:3, :3], T[:3, :3]) > cfg.knocked_tilt_deg
                or np.linalg.norm(T[:3, 3] - T0[:3, 3]) > cfg.knocked_shift_m):
            out.append(i)
    return tuple(out)


def carry_and_release(scene: SimScene, index: int, grasp: Grasp, path_world: np.ndarray) -> bool:
    """From a settled scene: grasp Layout.objects[index], bring its bottom centre to path_world[0],
    follow path_world (N, 3) [m], lower it onto what lies under the path's end and open the hand.
    Returns whether both fingers held the object when the carry began."""
    cfg, T = scene.cfg, grasp.T_world_from_grasp
    v = posed_vertices(scene, index)
    bottom = np.array([*(v[:, :2].min(0) + v[:, :2].max(0)) / 2, v[:, 2].min()])
    offset = T[:3, 3] - bottom  # hand origin relative to the object's bottom centre
    grasp_and_lift(scene, grasp)
    grasped = held(scene, index) == 2
    start = path_world[0] + offset
    up = hand.hand_position(scene)
    up[2] = max(up[2], start[2])
    hand.move_along(scene, np.stack([up, start]), cfg.carry_speed_m_s)
    hand.move_along(scene, path_world[1:] + offset, cfg.carry_speed_m_s)
    goal = path_world[-1]
    down = support_height_m(scene, goal[:2], index) + cfg.release_clearance_m - goal[2]
    hand.move_along(scene, [hand.hand_position(scene) + [0.0, 0.0, min(0.0, down)]], cfg.carry_speed_m_s / 2)
    hand.open_fingers(scene, scene.gripper.max_width_m / 2)
    hand.step(scene, cfg.close_s)
    hand.move_to(scene, hand.hand_position(scene) - T[:3, 2] * cfg.approach_m, cfg.approach_s)
    hand.step(scene, cfg.settle_s)
    return grasped


def pick_and_place(scene: SimScene, index: int, grasp: Grasp, path_world: np.ndarray,
                   goal_xy: np.ndarray | None = None) -> PlaceTrial:
    """Run one pick-and-place of Layout.objects[index] along path_world (N, 3) [m] from a fresh scene;
    the goal (2,) [m] is goal_xy, by default the path's end in xy (see PlaceTrial)."""
    path_world = np.asarray(path_world, float)
    goal = path_world[-1, :2] if goal_xy is None else np.asarray(goal_xy, float)
    settle(scene)
    rest = [hand.body_pose(scene, b) for b in scene.object_body_ids]
    try:
        grasped, reachable = carry_and_release(scene, index, grasp, path_world), True
    except Unreachable:
        grasped, reachable = held(scene, index) == 2, False
    v = posed_vertices(scene, index)
    error = float(np.linalg.norm((v[:, :2].min(0) + v[:, :2].max(0)) / 2 - goal))
    knocked = knocked_over(scene, rest, index)
    ok = reachable and grasped and error <= scene.cfg.place_tolerance_m and not knocked
    return PlaceTrial(bool(ok), grasped, error, knocked, reachable)
