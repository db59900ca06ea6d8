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

GUARD_STEPS = 5  # physics steps between contact checks while setting an object down
GUARD_BELOW_M = 0.01  # a guarded descent gives up this far below the floor
GRASP_CHOICES = 5  # an arm tries this many of the best grasps for one it can carry the object with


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


def floor_height_m(scene: SimScene, goal_xy: np.ndarray) -> float:
    """Top z [m] of the solid fixtures under goal_xy (2,), else the table's 0: the lowest an object set
    down there can go."""
    return max([0.0] + [f.top_m for f in scene.fixtures if f.solid and f.contains_xy(goal_xy)])


def support_height_m(scene: SimScene, goal_xy: np.ndarray, skip: int) -> float:
    """Top z [m] of whatever lies under goal_xy (2,) (objects other than `skip`, solid fixtures, else the
    table at 0)."""
    top = floor_height_m(scene, goal_xy)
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


def carry_waypoints(scene: SimScene, index: int, grasp: Grasp, path_world: np.ndarray) -> np.ndarray:
    """Hand positions (K, 3) [m] of a pick-and-place from the settled scene, after the pre-grasp: the
    grasp, the lift, up to the path's start height, the path (its points carry the object's bottom
    centre), down to cfg.release_clearance_m above the support expected under the path's end, and
    back along the approach by cfg.approach_m (the retreat once the object is let go)."""
    cfg, T = scene.cfg, grasp.T_world_from_grasp
    v = posed_vertices(scene, index)
    bottom = np.array([*(v[:, :2].min(0) + v[:, :2].max(0)) / 2, v[:, 2].min()])
    offset = T[:3, 3] - bottom  # hand origin relative to the object's bottom centre
    lift = T[:3, 3] + [0.0, 0.0, cfg.lift_m]
    start = path_world[0] + offset
    up = np.array([*lift[:2], max(lift[2], start[2])])
    goal = path_world[-1]
    down = support_height_m(scene, goal[:2], index) + cfg.release_clearance_m - goal[2]
    release = path_world[-1] + offset + [0.0, 0.0, min(0.0, down)]
    return np.concatenate([[T[:3, 3], lift, up], path_world + offset, [release, release - T[:3, 2] * cfg.approach_m]])


def resting(scene: SimScene, index: int) -> bool:
    """Whether Layout.objects[index] is held up from below now: a contact with the world (table,
    fixtures) or another object whose normal is within 45° of vertical (a side touch does not count)."""
    d, m = scene.data, scene.model
    body = scene.object_body_ids[index]
    support = {0} | (set(scene.object_body_ids) - {body})
    n = d.ncon
    b1, b2 = m.geom_bodyid[d.contact.geom1[:n]], m.geom_bodyid[d.contact.geom2[:n]]
    mine = ((b1 == body) & np.isin(b2, list(support))) | ((b2 == body) & np.isin(b1, list(support)))
    return bool(np.any(mine & (np.abs(d.contact.frame[:n, 2]) > np.sqrt(0.5))))


def lower_until_resting(scene: SimScene, index: int, floor_m: float) -> bool:
    """Lower the hand straight down at cfg.place_speed_m_s until the carried object rests on something
    (see `resting`, checked every GUARD_STEPS physics steps) or its bottom is GUARD_BELOW_M under
    floor_m [m]. Returns whether it came to rest."""
    cfg = scene.cfg
    depth = float(posed_vertices(scene, index)[:, 2].min()) - floor_m + GUARD_BELOW_M
    if resting(scene, index) or depth <= 0:
        return resting(scene, index)
    p0 = hand.hand_position(scene)
    n = max(1, round(depth / cfg.place_speed_m_s / cfg.timestep_s))
    pts = p0 - np.outer(np.arange(1, n + 1) / n, [0.0, 0.0, depth])
    for k in range(0, n, GUARD_STEPS):
        hand.follow(scene, pts[k:k + GUARD_STEPS])
        if resting(scene, index):
            return True
    return False


def carry_and_release(scene: SimScene, index: int, grasp: Grasp, path_world: np.ndarray) -> bool:
    """From a settled scene: grasp Layout.objects[index], bring its bottom centre to path_world[0],
    follow path_world (N, 3) [m], lower it until it rests on what lies under the path's end (fast down
    to just above the support expected there, then slowly, see `lower_until_resting`) and open the
    hand. Returns whether both fingers held the object when the carry began."""
    cfg, T = scene.cfg, grasp.T_world_from_grasp
    wp = carry_waypoints(scene, index, grasp, path_world)
    grasp_and_lift(scene, grasp)
    grasped = held(scene, index) == 2
    hand.move_along(scene, wp[2:4], cfg.carry_speed_m_s)
    hand.move_along(scene, wp[4:-2], cfg.carry_speed_m_s)
    hand.move_along(scene, wp[-2:-1], cfg.carry_speed_m_s / 2)
    lower_until_resting(scene, index, floor_height_m(scene, path_world[-1, :2]))
    hand.open_fingers(scene, scene.gripper.max_width_m / 2)
    hand.step(scene, cfg.close_s)
    hand.move_to(scene, hand.hand_position(scene) - T[:3, 2] * cfg.approach_m, cfg.approach_s)
    hand.step(scene, cfg.settle_s)
    return grasped


def plan_carry(scene: SimScene, index: int, grasps: list[Grasp], path_world: np.ndarray,
               top_k: int = GRASP_CHOICES) -> tuple[Grasp, np.ndarray | None] | None:
    """(grasp, arm posture) to carry Layout.objects[index] along path_world (N, 3) [m] with; None
    without grasps. The floating hand takes grasps[0] (posture None). An arm takes the first of the
    top_k grasps, with the first of `arm.POSTURES` that parks it and guides its IK, whose whole motion
    its IK follows with the arm clear of everything but the object (`arm_drive.motion_clear`, a dry run
    from the settled scene); else grasps[0] in the home posture. Leaves the scene settled."""
    if not grasps:
        return None
    if scene.arm is None:
        return grasps[0], None
    from bopask.sim.arm import POSTURES
    from bopask.sim.arm_drive import motion_clear

    path_world, rig = np.asarray(path_world, float), scene.arm
    body, q_home = scene.object_body_ids[index], rig.q_home
    try:
        for g in grasps[:top_k]:
            T_pre = g.T_world_from_grasp.copy()
            T_pre[:3, 3] -= T_pre[:3, 2] * scene.cfg.approach_m
            half = min(g.width_m + scene.cfg.open_margin_m, scene.gripper.max_width_m) / 2
            for q in POSTURES:
                rig.set_posture(q)
                settle(scene)
                if motion_clear(scene, T_pre, carry_waypoints(scene, index, g, path_world), body, half):
                    return g, q
        return grasps[0], None
    finally:
        rig.set_posture(q_home)
        settle(scene)


def pick_and_place(scene: SimScene, index: int, grasp: Grasp, path_world: np.ndarray,
                   goal_xy: np.ndarray | None = None, posture: np.ndarray | None = None) -> PlaceTrial:
    """Run one pick-and-place of Layout.objects[index] along path_world (N, 3) [m] from a fresh scene;
    the goal (2,) [m] is goal_xy, by default the path's end in xy (see PlaceTrial); an arm parked in
    and guided by `posture` (7,) [rad] for this run when given (see `plan_carry`)."""
    path_world = np.asarray(path_world, float)
    goal = path_world[-1, :2] if goal_xy is None else np.asarray(goal_xy, float)
    q_home = None if scene.arm is None or posture is None else scene.arm.q_home
    if q_home is not None:
        scene.arm.set_posture(posture)
    try:
        settle(scene)
        rest = [hand.body_pose(scene, b) for b in scene.object_body_ids]
        try:
            grasped, reachable = carry_and_release(scene, index, grasp, path_world), True
        except Unreachable:
            grasped, reachable = held(scene, index) == 2, False
    finally:
        if q_home is not None:
            scene.arm.set_posture(q_home)
    v = posed_vertices(scene, index)
    error = float(np.linalg.norm((v[:, :2].min(0) + v[:, :2].max(0)) / 2 - goal))
    knocked = knocked_over(scene, rest, index)
    ok = reachable and grasped and error <= scene.cfg.place_tolerance_m and not knocked
    return PlaceTrial(bool(ok), grasped, error, knocked, reachable)
