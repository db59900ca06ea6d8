"""Pick and place: grasp an object, carry it along a planned 3D path, set it down at the goal.

The path (bopask.plan) is the line the carried object's bottom centre follows, so that the object
hangs no lower than the planned height. At the path's end the object is set down where it will stand
(`set_down_xy`): right there when what lies under it bears it stably (the table, a flat top, a bowl's
floor), else on the nearest free spot of the support beside it. The floating hand chooses its grasp and
that spot so that its motion keeps clear of the other objects (`plan_carry`, dry runs by
`bopask.sim.sweep.Sweep`): an approach that does not sweep the palm through a neighbour, and a descent,
release and retreat at the spot that neither the hand nor the object touches anything on.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from itertools import islice

import mujoco
import numpy as np
from scipy.spatial import ConvexHull, QhullError

from bopask.grasp.types import Grasp
from bopask.sim import hand
from bopask.sim.floating import FloatingHand
from bopask.sim.scene import SimScene, Unreachable, body_pose, posed_vertices
from bopask.sim.sweep import Sweep
from bopask.sim.trial import grasp_and_lift, grasp_trial, held, rested_grasp, settle

GUARD_STEPS = 5  # physics steps between contact checks while setting an object down
GUARD_BELOW_M = 0.01  # a guarded descent gives up this far below the floor
GRASP_CHOICES = 5  # an arm tries this many of the best grasps for one it can carry the object with
SUPPORT_GRID = 7  # rays per side probing the support under a set-down footprint
SUPPORT_LEVEL_M = 0.004  # a free spot is level to this across its footprint
SUPPORT_TILT_DEG = 8.0  # the object comes to bear on the support points it reaches tilting by at most this
SPOT_STEP_M = 0.01  # radial step of the search for a free set-down spot
SPOT_MAX_M = 0.25  # ... up to this far from the path's end
SPOT_DIRECTIONS = 16
PROBE_S = 0.6  # [s] a set-down spot is tried by letting the object settle there alone this long
PROBE_DROP_M = 0.002  # ... from this high above the support
PROBE_TILT_DEG = 10.0  # ... it stands there when it turns by at most this
PROBE_SHIFT_M = 0.02  # ... and drifts by at most this in xy
PROBE_OTHERS_TILT_DEG = 5.0  # ... and no other object turns by more than this
PROBE_OTHERS_SHIFT_M = 0.01  # ... or moves by more than this
SWEEP_MARGIN_M = 0.01  # the hand and the carried object keep this from other objects in the dry runs
SWING_DEG = 10.0  # a carry's grasp holds the object through a grasp trial turning it by at most this
SPOT_TRIES = 64  # a grasp's set-down is dry-run at this many spots at most (then the first is taken)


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


def _object_under(scene: SimScene, index: int, xy: np.ndarray) -> int | None:
    """Layout index of the tallest object other than `index` whose xy box (current pose) holds xy (2,) [m]."""
    best, top = None, -np.inf
    for k in range(len(scene.object_body_ids)):
        v = posed_vertices(scene, k)
        if k != index and np.all(xy >= v[:, :2].min(0)) and np.all(xy <= v[:, :2].max(0)) and v[:, 2].max() > top:
            best, top = k, float(v[:, 2].max())
    return best


def spot_candidates(scene: SimScene, index: int, path_world: np.ndarray,
                    goal_index: int | None = None) -> Iterator[tuple[np.ndarray, float]]:
    """Set-down spots (xy (2,) [m], support top z [m]) for Layout.objects[index] carried to path_world[-1]
    (N, 3) [m], best first, from the settled scene: the path's end when what lies under the object's
    footprint there bears it stably (`stable_support_m`); then the free level spots around it (rings every
    SPOT_STEP_M up to SPOT_MAX_M, SPOT_DIRECTIONS each, starting from the side the path arrives from),
    those whose footprint comes closest to the object it is brought to first (`goal_index`, by default
    the tallest under the path's end), nearest the end among equals."""
    path_world = np.asarray(path_world, float)
    end = path_world[-1, :2]
    half = footprint_m(scene, index)
    if (top := stable_support_m(scene, index, end, half, free=False)) is not None:
        yield end, top
    back = path_world[0, :2] - end
    a0 = float(np.arctan2(back[1], back[0])) if np.linalg.norm(back) > 1e-9 else 0.0
    angles = a0 + 2 * np.pi * np.arange(SPOT_DIRECTIONS) / SPOT_DIRECTIONS
    radii = np.arange(SPOT_STEP_M, SPOT_MAX_M + 1e-9, SPOT_STEP_M)
    xy = (end + radii[:, None, None] * np.stack([np.cos(angles), np.sin(angles)], -1)[None]).reshape(-1, 2)
    # a taller neighbour's box may hold the path's end too: the goal, when known, is the one to be near
    under = _object_under(scene, index, end) if goal_index is None else goal_index
    if under is not None:  # stable sort: ring order among spots as close to the goal's footprint
        v = posed_vertices(scene, under)[:, :2]
        gap = np.linalg.norm(np.maximum(0.0, np.maximum(v.min(0) - (xy + half), (xy - half) - v.max(0))), axis=1)
        xy = xy[np.argsort(np.round(gap / SPOT_STEP_M), kind="stable")]
    for p in xy:
        if (top := stable_support_m(scene, index, p, half, free=True)) is not None:
            yield p, top


def stands_there(scene: SimScene, index: int, xy: np.ndarray, top_m: float) -> bool:
    """Whether Layout.objects[index], let go alone PROBE_DROP_M above top_m [m] with its footprint centred
    at xy (2,) [m] (orientation as it rests now), comes to rest there as set (PROBE_TILT_DEG, PROBE_SHIFT_M)
    without moving any other object (PROBE_OTHERS_*), after PROBE_S of physics in a scratch copy of the
    settled scene (the scene itself is untouched)."""
    m, body = scene.model, scene.object_body_ids[index]
    d = mujoco.MjData(m)
    d.qpos[:] = scene.data.qpos
    v = posed_vertices(scene, index)
    bottom = np.array([*(v[:, :2].min(0) + v[:, :2].max(0)) / 2, v[:, 2].min()])
    adr = int(m.jnt_qposadr[m.body_jntadr[body]])
    d.qpos[adr:adr + 3] += np.array([*xy, top_m + PROBE_DROP_M]) - bottom
    mujoco.mj_forward(m, d)
    rest = {b: (d.xpos[b].copy(), d.xmat[b].reshape(3, 3).copy()) for b in scene.object_body_ids}
    for _ in range(round(PROBE_S / scene.cfg.timestep_s)):
        mujoco.mj_step(m, d)
    for b, (p0, R0) in rest.items():
        tilt, shift = _tilt_deg(R0, d.xmat[b].reshape(3, 3)), d.xpos[b] - p0
        if b == body and (tilt > PROBE_TILT_DEG or np.linalg.norm(shift[:2]) > PROBE_SHIFT_M):
            return False
        if b != body and (tilt > PROBE_OTHERS_TILT_DEG or np.linalg.norm(shift) > PROBE_OTHERS_SHIFT_M):
            return False
    return True


def set_down_clear(scene: SimScene, index: int, grasp: Grasp, path_world: np.ndarray,
                   spot: tuple[np.ndarray, float], sweep: Sweep) -> bool:
    """Whether the floating hand, holding Layout.objects[index] by `grasp`, moves from the path's end
    across and down to the release above `spot` (xy, support top) with neither the hand nor the object
    touching another object, and then the hand, opened, the last release_clearance_m down and back along
    its approach by cfg.approach_m (see `carry_waypoints`), all within `sweep`'s margin."""
    cfg, T = scene.cfg, grasp.T_world_from_grasp
    wp = carry_waypoints(scene, index, grasp, path_world, spot)
    if not sweep.clear(T[:3, :3], wp[-4:-1], grasp.width_m / 2, T):
        return False
    down = wp[-2] - [0.0, 0.0, cfg.release_clearance_m]
    return sweep.clear(T[:3, :3], np.stack([wp[-2], down, down - T[:3, 2] * cfg.approach_m]),
                       release_opening_m(scene, grasp))


def set_down_xy(scene: SimScene, index: int, path_world: np.ndarray, grasp: Grasp | None = None,
                sweep: Sweep | None = None, goal_index: int | None = None) -> tuple[np.ndarray, float]:
    """(xy (2,) [m], support top z [m]) where Layout.objects[index], carried to path_world[-1] (N, 3)
    [m], is set down, from the settled scene: the first of `spot_candidates` (near `goal_index`) where it stands
    (`stands_there`) and, with the floating hand's `grasp`, whose set-down is clear (`set_down_clear`,
    with `sweep` when given), of the first SPOT_TRIES; else the first candidate; else the path's end over
    the highest surface found there."""
    path_world = np.asarray(path_world, float)
    if grasp is not None and sweep is None and isinstance(scene.driver, FloatingHand):
        sweep = Sweep(scene, index, SWEEP_MARGIN_M)
    first = None
    for spot in islice(spot_candidates(scene, index, path_world, goal_index), SPOT_TRIES):
        first = first or spot
        if ((sweep is None or grasp is None or set_down_clear(scene, index, grasp, path_world, spot, sweep))
                and stands_there(scene, index, *spot)):
            return spot
    if first is not None:
        return first
    end = path_world[-1, :2]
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


def carry_and_release(scene: SimScene, index: int, grasp: Grasp, path_world: np.ndarray,
                      spot: tuple[np.ndarray, float] | None = None) -> tuple[bool, bool]:
    """From a settled scene: grasp Layout.objects[index], bring its bottom centre to path_world[0],
    follow path_world (N, 3) [m], move across to the set-down spot (`spot` as `set_down_xy` returns it,
    by default `set_down_xy` for this grasp), lower it until it rests on the support there (fast down to
    just above it, then slowly, see `lower_until_resting`) and open the hand. Returns (both fingers held
    the object when the carry began, the object turned past cfg.knocked_tilt_deg between the release and
    the end)."""
    cfg, T = scene.cfg, grasp.T_world_from_grasp
    spot = set_down_xy(scene, index, path_world, grasp) if spot is None else spot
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


@dataclass(frozen=True)
class Carry:
    """How a pick-and-place is run: the grasp, the arm posture (7,) [rad] (None: the floating hand, or
    the arm's home) and the set-down spot (xy (2,) [m], support top z [m]; None: `set_down_xy`'s)."""

    grasp: Grasp
    posture: np.ndarray | None = None
    spot: tuple[np.ndarray, float] | None = None


def approach_clear(scene: SimScene, grasp: Grasp, sweep: Sweep) -> bool:
    """Whether the floating hand, fingers open for `grasp`, reaches it from the pre-grasp (cfg.approach_m
    back along its approach) without coming within the sweep's margin of another object."""
    T = grasp.T_world_from_grasp
    pre = T[:3, 3] - T[:3, 2] * scene.cfg.approach_m
    return sweep.clear(T[:3, :3], np.stack([pre, T[:3, 3]]), (grasp.width_m + scene.cfg.open_margin_m) / 2)


def _floating_carry(scene: SimScene, index: int, grasps: list[Grasp], path_world: np.ndarray,
                    top_k: int, goal_index: int | None) -> Carry:
    """The floating hand's Carry (see `plan_carry`), from the settled scene."""
    sweep = Sweep(scene, index, SWEEP_MARGIN_M)
    found: list[tuple[np.ndarray, float]] = []
    more = spot_candidates(scene, index, path_world, goal_index)

    def spots() -> Iterator[tuple[np.ndarray, float]]:
        """The candidates in order, each probed once for all grasps (most carries stop at the first few)."""
        yield from found
        for spot in more:
            found.append(spot)
            yield spot

    fallback = None
    for g_laid in grasps[:top_k]:
        g = rested_grasp(scene, index, g_laid)  # where it is executed (see `pick_and_place`)
        if not approach_clear(scene, g, sweep):
            continue
        # picked, lifted and shaken, it neither slips out nor swings in the fingers: nor will it in the carry
        R_rest = body_pose(scene, scene.object_body_ids[index])[:3, :3]
        holds = grasp_trial(scene, index, g_laid).success
        holds = holds and _tilt_deg(R_rest, body_pose(scene, scene.object_body_ids[index])[:3, :3]) <= SWING_DEG
        settle(scene)
        if not holds:
            continue
        for spot in islice(spots(), SPOT_TRIES):
            if set_down_clear(scene, index, g, path_world, spot, sweep) and stands_there(scene, index, *spot):
                T = g.T_world_from_grasp
                if sweep.clear(T[:3, :3], carry_waypoints(scene, index, g, path_world, spot)[:-3], g.width_m / 2, T):
                    return Carry(g_laid, None, spot)
                fallback = fallback or Carry(g_laid, None, spot)
                break
    # none passed them all: grasps[0] still sets down where neither the hand nor the object hits a neighbour
    return fallback or Carry(grasps[0], None, set_down_xy(scene, index, path_world,
                                                          rested_grasp(scene, index, grasps[0]), sweep, goal_index))


def plan_carry(scene: SimScene, index: int, grasps: list[Grasp], path_world: np.ndarray,
               top_k: int = GRASP_CHOICES, goal_index: int | None = None) -> Carry | None:
    """How to carry Layout.objects[index] along path_world (N, 3) [m] to be set down near Layout.objects
    [goal_index] (by default the object under the path's end); None without grasps. The floating
    hand takes, of the top_k grasps whose approach is clear (`approach_clear`) and that hold the object
    through a grasp trial (`bopask.sim.trial.grasp_trial`: lift and shake) turning by at most SWING_DEG
    in the fingers, the first with a set-down
    spot whose set-down is clear and where the object stands (`set_down_xy`'s candidates in order), and
    among those the first whose lift and carry along the path keep the object and the hand clear too
    (objects it touches at rest may stay touching until it has left them); else grasps[0] and
    `set_down_xy`'s spot for it (a clear set-down where it stands). An arm takes the first of the top_k
    grasps, with the first of the driver's `postures` that parks it and guides its IK, whose whole motion
    its IK follows with the arm clear of everything but the object (`HandDriver.motion_clear`, a dry run
    from the settled scene; set down by `set_down_xy` near the object under the path's end); else
    grasps[0] in the home posture. Leaves the scene settled."""
    if not grasps:
        return None
    path_world, driver = np.asarray(path_world, float), scene.driver
    if not driver.postures:  # a floating hand reaches every grasp the same way
        settle(scene)
        return _floating_carry(scene, index, grasps, path_world, top_k, goal_index)
    body, q_home = scene.object_body_ids[index], driver.posture
    try:
        for g in grasps[:top_k]:
            T_pre = g.T_world_from_grasp.copy()
            T_pre[:3, 3] -= T_pre[:3, 2] * scene.cfg.approach_m
            half = min(g.width_m + scene.cfg.open_margin_m, scene.gripper.max_width_m) / 2
            for q in driver.postures:
                driver.set_posture(q)
                settle(scene)
                if driver.motion_clear(scene, T_pre, carry_waypoints(scene, index, g, path_world), body, half):
                    return Carry(g, q)
        return Carry(grasps[0])
    finally:
        driver.set_posture(q_home)
        settle(scene)


def pick_and_place(scene: SimScene, index: int, grasp: Grasp, path_world: np.ndarray,
                   goal_xy: np.ndarray | None = None, posture: np.ndarray | None = None,
                   goal_index: int | None = None, spot: tuple[np.ndarray, float] | None = None) -> PlaceTrial:
    """Run one pick-and-place of Layout.objects[index] along path_world (N, 3) [m] from a fresh scene
    (see PlaceTrial). The goal: with `goal_index`, the object it is to be brought to (success: the
    footprints at most cfg.place_tolerance_m apart, beside or on top); else the point goal_xy (2,) [m],
    by default the path's end in xy (success: the object's centre within cfg.place_tolerance_m of it).
    An arm is parked in and guided by `posture` (7,) [rad] for this run when given, and the object is set
    down at `spot` when given (see `plan_carry`). `grasp` is on the object as laid out and moves with it as
    it settles (`rested_grasp`)."""
    path_world = np.asarray(path_world, float)
    goal = path_world[-1, :2] if goal_xy is None else np.asarray(goal_xy, float)
    q_home = None if posture is None else scene.driver.posture
    if q_home is not None:
        scene.driver.set_posture(posture)
    try:
        settle(scene)
        rest = [body_pose(scene, b) for b in scene.object_body_ids]
        try:
            (grasped, tipped), reachable = carry_and_release(scene, index, rested_grasp(scene, index, grasp),
                                                             path_world, spot), True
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
