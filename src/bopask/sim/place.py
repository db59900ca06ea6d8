"""Pick and place: grasp an object, carry it along a planned 3D path, set it down at the goal.

The path (bopask.plan) is a collision-free line for a point: the carried object's bottom centre
follows it, so that the object hangs no lower than the planned height. At the path's end the object is
set down where it will stand (`set_down_xy`): right there when what lies under it bears it stably (the
table, a flat top, a bowl's floor), else on the nearest free spot of the support beside it.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.spatial import ConvexHull, QhullError

from bopask.grasp.types import Grasp
from bopask.sim import hand
from bopask.sim.scene import SimScene, Unreachable, body_pose, posed_vertices
from bopask.sim.trial import grasp_and_lift, held, settle

GUARD_STEPS = 5  # physics steps between contact checks while setting an object down
GUARD_BELOW_M = 0.01  # a guarded descent gives up this far below the floor
GRASP_CHOICES = 5  # an arm tries this many of the best grasps for one it can carry the object with
SUPPORT_GRID = 7  # rays per side probing the support under a set-down footprint
SUPPORT_LEVEL_M = 0.004  # a free spot is level to this across its footprint
SUPPORT_TILT_DEG = 8.0  # the object comes to bear on the support points it reaches tilting by at most this
SPOT_STEP_M = 0.01  # radial step of the search for a free set-down spot
SPOT_MAX_M = 0.25  # ... up to this far from the path's end
SPOT_DIRECTIONS = 16


@dataclass(frozen=True)
class PlaceTrial:
    """Outcome of one pick-and-place. `success`: both fingers held the object, it was set down and stays
    as it was let go (not `tipped`), it lies within cfg.place_tolerance_m of the goal (see `error_m`) and
    no other object was knocked over."""

    success: bool
    grasped: bool  # both fingers on the object when the carry began
    error_m: float  # goal xy: distance of the object's centre from it; goal object: gap between the
    # footprints (xy boxes) of the two objects, 0 when they overlap (set on top) [m]
    knocked: tuple[int, ...]  # Layout indices of other objects tilted or shifted past the limits
    reachable: bool = True  # False: an arm could not follow the motion (IK failed) and stopped there
    tipped: bool = False  # the carried object turned past cfg.knocked_tilt_deg after it was let go


def floor_height_m(scene: SimScene, goal_xy: np.ndarray) -> float:
    """Top z [m] of the solid fixtures under goal_xy (2,), else the table's 0: the lowest an object set
    down there can go."""
    return max([0.0] + [f.top_m for f in scene.fixtures if f.solid and f.contains_xy(goal_xy)])


def support_heights_m(scene: SimScene, points_xy: np.ndarray, skip: int) -> np.ndarray:
    """Height z [m] (P,) of the first solid surface straight below each of points_xy (P, 2) [m] in the
    simulated scene (objects other than `skip`, solid fixtures, the table; the hand and arm are looked
    through), -inf where nothing is below."""
    m, d = scene.model, scene.data
    objects = set(scene.object_body_ids) - {scene.object_body_ids[skip]}
    top = max(float(np.max(d.xpos[:, 2])), 0.0) + 1.0  # above every body
    geom = np.array([-1], np.int32)
    down = np.array([0.0, 0.0, -1.0])
    out = np.full(len(points_xy), -np.inf)
    for k, xy in enumerate(points_xy):
        z = top
        while (dist := mujoco.mj_ray(m, d, np.array([xy[0], xy[1], z]), down, None, 1, -1, geom)) >= 0:
            z -= dist
            g = int(geom[0])
            body = int(m.geom_bodyid[g])
            if (body == 0 or body in objects) and (m.geom_contype[g] or m.geom_conaffinity[g]):
                out[k] = z
                break
            z -= 1e-4  # through a geom that bears nothing (the hand, the carried object, a drawn area)
    return out


def footprint_m(scene: SimScene, index: int) -> np.ndarray:
    """Half-extents (2,) [m] of Layout.objects[index]'s xy box at its current simulated pose."""
    v = posed_vertices(scene, index)[:, :2]
    return (v.max(0) - v.min(0)) / 2


def stable_support_m(scene: SimScene, index: int, center_xy: np.ndarray, half_xy: np.ndarray,
                     free: bool) -> float | None:
    """Top z [m] of the support under a footprint (box of half-extents half_xy (2,) [m] centred at
    center_xy (2,) [m]) of Layout.objects[index] when it bears the object stably, else None. Stable:
    the probed points the footprint reaches tilting by at most SUPPORT_TILT_DEG (within tan · its
    smaller side of the highest) surround its centre (it lies in their convex hull, shrunk to a third
    about its centroid, so that the object does not tip over an edge). `free` instead: the support is
    level to SUPPORT_LEVEL_M across the footprint grown by `release_room_m` (nothing else stands there,
    room for the fingers)."""
    grow = half_xy + (release_room_m(scene) if free else 0.0)
    u = np.linspace(-1.0, 1.0, SUPPORT_GRID)
    pts = center_xy + np.stack(np.meshgrid(u, u), -1).reshape(-1, 2) * grow
    h = support_heights_m(scene, pts, index)
    if not np.all(np.isfinite(h)):
        return None
    top = float(h.max())
    if free:
        return top if bool(np.all(h >= top - SUPPORT_LEVEL_M)) else None
    reach_m = np.tan(np.radians(SUPPORT_TILT_DEG)) * 2 * float(half_xy.min())
    on = pts[(h >= top - reach_m) & np.all(np.abs(pts - center_xy) <= half_xy + 1e-9, axis=1)]
    if len(on) < 3:
        return None
    try:
        hull = on[ConvexHull(on).vertices]
    except QhullError:  # collinear: an edge or a ridge
        return None
    core = hull.mean(0) + (hull - hull.mean(0)) / 3  # counter-clockwise, as ConvexHull orders 2D hulls
    edge, to_c = np.roll(core, -1, axis=0) - core, center_xy - core
    inside = np.all(edge[:, 0] * to_c[:, 1] - edge[:, 1] * to_c[:, 0] >= 0)
    return top if inside else None


def release_opening_m(scene: SimScene, grasp: Grasp) -> float:
    """Half opening [m] the fingers open to when letting go: as wide as for the pick, no wider."""
    return min(grasp.width_m + scene.cfg.open_margin_m, scene.gripper.max_width_m) / 2


def release_room_m(scene: SimScene) -> float:
    """Free margin [m] a footprint set down beside others needs: a finger and its opening beyond the object."""
    return scene.gripper.finger_thickness_m + scene.cfg.open_margin_m / 2


def set_down_xy(scene: SimScene, index: int, path_world: np.ndarray) -> tuple[np.ndarray, float]:
    """(xy (2,) [m], support top z [m]) where Layout.objects[index], carried to path_world[-1] (N, 3)
    [m], is set down, from the settled scene: the path's end when what lies under the object's footprint
    there bears it stably (`stable_support_m`), else the nearest free level spot around it (rings every
    SPOT_STEP_M up to SPOT_MAX_M, SPOT_DIRECTIONS each, starting from the side the path arrives from);
    the path's end over the highest surface found there when no spot qualifies."""
    end = np.asarray(path_world, float)[-1, :2]
    half = footprint_m(scene, index)
    top = stable_support_m(scene, index, end, half, free=False)
    if top is not None:
        return end, top
    back = np.asarray(path_world, float)[0, :2] - end
    a0 = float(np.arctan2(back[1], back[0])) if np.linalg.norm(back) > 1e-9 else 0.0
    angles = a0 + 2 * np.pi * np.arange(SPOT_DIRECTIONS) / SPOT_DIRECTIONS
    for r in np.arange(SPOT_STEP_M, SPOT_MAX_M + 1e-9, SPOT_STEP_M):
        for a in angles:
            xy = end + r * np.array([np.cos(a), np.sin(a)])
            if (top := stable_support_m(scene, index, xy, half, free=True)) is not None:
                return xy, top
    return end, float(support_heights_m(scene, end[None], index).max())


def footprint_gap_m(scene: SimScene, a: int, b: int) -> float:
    """Gap [m] between the xy boxes of Layout.objects a and b at their current simulated poses (0 when
    they overlap)."""
    va, vb = posed_vertices(scene, a)[:, :2], posed_vertices(scene, b)[:, :2]
    gap = np.maximum(0.0, np.maximum(va.min(0) - vb.max(0), vb.min(0) - va.max(0)))
    return float(np.linalg.norm(gap))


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
        T = body_pose(scene, scene.object_body_ids[i])
        if (_tilt_deg(T0[:3, :3], T[:3, :3]) > cfg.knocked_tilt_deg
                or np.linalg.norm(T[:3, 3] - T0[:3, 3]) > cfg.knocked_shift_m):
            out.append(i)
    return tuple(out)


def carry_waypoints(scene: SimScene, index: int, grasp: Grasp, path_world: np.ndarray,
                    spot: tuple[np.ndarray, float] | None = None) -> np.ndarray:
    """Hand positions (K, 3) [m] of a pick-and-place from the settled scene, after the pre-grasp: the
    grasp, the lift, up to the path's start height, the path (its points carry the object's bottom
    centre), across at the end's height to the set-down spot (`set_down_xy`, or `spot` as it returns),
    down to cfg.release_clearance_m above the support there, and back along the approach by
    cfg.approach_m (the retreat once the object is let go)."""
    cfg, T = scene.cfg, grasp.T_world_from_grasp
    xy, top = set_down_xy(scene, index, path_world) if spot is None else spot
    v = posed_vertices(scene, index)
    bottom = np.array([*(v[:, :2].min(0) + v[:, :2].max(0)) / 2, v[:, 2].min()])
    offset = T[:3, 3] - bottom  # hand origin relative to the object's bottom centre
    lift = T[:3, 3] + [0.0, 0.0, cfg.lift_m]
    start = path_world[0] + offset
    up = np.array([*lift[:2], max(lift[2], start[2])])
    over = np.array([*xy, path_world[-1, 2]])
    release = over + offset + [0.0, 0.0, min(0.0, top + cfg.release_clearance_m - over[2])]
    return np.concatenate([[T[:3, 3], lift, up], path_world + offset,
                           [over + offset, release, release - T[:3, 2] * cfg.approach_m]])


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


def carry_and_release(scene: SimScene, index: int, grasp: Grasp, path_world: np.ndarray) -> tuple[bool, bool]:
    """From a settled scene: grasp Layout.objects[index], bring its bottom centre to path_world[0],
    follow path_world (N, 3) [m], move across to the set-down spot (`set_down_xy`), lower it until it
    rests on the support there (fast down to just above it, then slowly, see `lower_until_resting`) and
    open the hand. Returns (both fingers held the object when the carry began, the object turned past
    cfg.knocked_tilt_deg between the release and the end)."""
    cfg, T = scene.cfg, grasp.T_world_from_grasp
    spot = set_down_xy(scene, index, path_world)
    wp = carry_waypoints(scene, index, grasp, path_world, spot)
    grasp_and_lift(scene, grasp)
    grasped = held(scene, index) == 2
    hand.move_along(scene, wp[2:4], cfg.carry_speed_m_s)
    hand.move_along(scene, wp[4:-2], cfg.carry_speed_m_s)
    hand.move_along(scene, wp[-2:-1], cfg.carry_speed_m_s / 2)
    lower_until_resting(scene, index, min(spot[1], floor_height_m(scene, spot[0])))
    R_let_go = body_pose(scene, scene.object_body_ids[index])[:3, :3]
    hand.open_fingers(scene, release_opening_m(scene, grasp))
    hand.step(scene, cfg.close_s)
    hand.move_to(scene, hand.hand_position(scene) - T[:3, 2] * cfg.approach_m, cfg.approach_s)
    hand.step(scene, cfg.settle_s)
    R_end = body_pose(scene, scene.object_body_ids[index])[:3, :3]
    return grasped, _tilt_deg(R_let_go, R_end) > cfg.knocked_tilt_deg


def plan_carry(scene: SimScene, index: int, grasps: list[Grasp], path_world: np.ndarray,
               top_k: int = GRASP_CHOICES) -> tuple[Grasp, np.ndarray | None] | None:
    """(grasp, arm posture) to carry Layout.objects[index] along path_world (N, 3) [m] with; None
    without grasps. The floating hand takes grasps[0] (posture None). An arm takes the first of the
    top_k grasps, with the first of the driver's `postures` that parks it and guides its IK, whose whole motion
    its IK follows with the arm clear of everything but the object (`HandDriver.motion_clear`, a dry run
    from the settled scene); else grasps[0] in the home posture. Leaves the scene settled."""
    if not grasps:
        return None
    driver = scene.driver
    if not driver.postures:  # a floating hand reaches every grasp the same way
        return grasps[0], None
    path_world, body, q_home = np.asarray(path_world, float), scene.object_body_ids[index], driver.posture
    try:
        for g in grasps[:top_k]:
            T_pre = g.T_world_from_grasp.copy()
            T_pre[:3, 3] -= T_pre[:3, 2] * scene.cfg.approach_m
            half = min(g.width_m + scene.cfg.open_margin_m, scene.gripper.max_width_m) / 2
            for q in driver.postures:
                driver.set_posture(q)
                settle(scene)
                if driver.motion_clear(scene, T_pre, carry_waypoints(scene, index, g, path_world), body, half):
                    return g, q
        return grasps[0], None
    finally:
        driver.set_posture(q_home)
        settle(scene)


def pick_and_place(scene: SimScene, index: int, grasp: Grasp, path_world: np.ndarray,
                   goal_xy: np.ndarray | None = None, posture: np.ndarray | None = None,
                   goal_index: int | None = None) -> PlaceTrial:
    """Run one pick-and-place of Layout.objects[index] along path_world (N, 3) [m] from a fresh scene
    (see PlaceTrial). The goal: with `goal_index`, the object it is to be brought to (success: the
    footprints at most cfg.place_tolerance_m apart, beside or on top); else the point goal_xy (2,) [m],
    by default the path's end in xy (success: the object's centre within cfg.place_tolerance_m of it).
    An arm is parked in and guided by `posture` (7,) [rad] for this run when given (see `plan_carry`)."""
    path_world = np.asarray(path_world, float)
    goal = path_world[-1, :2] if goal_xy is None else np.asarray(goal_xy, float)
    q_home = None if posture is None else scene.driver.posture
    if q_home is not None:
        scene.driver.set_posture(posture)
    try:
        settle(scene)
        rest = [body_pose(scene, b) for b in scene.object_body_ids]
        try:
            (grasped, tipped), reachable = carry_and_release(scene, index, grasp, path_world), True
        except Unreachable:
            grasped, tipped, reachable = held(scene, index) == 2, False, False
    finally:
        if q_home is not None:
            scene.driver.set_posture(q_home)
    if goal_index is None:
        v = posed_vertices(scene, index)
        error = float(np.linalg.norm((v[:, :2].min(0) + v[:, :2].max(0)) / 2 - goal))
    else:
        error = footprint_gap_m(scene, index, goal_index)
    knocked = knocked_over(scene, rest, index)
    ok = reachable and grasped and not tipped and error <= scene.cfg.place_tolerance_m and not knocked
    return PlaceTrial(bool(ok), grasped, error, knocked, reachable, tipped)
