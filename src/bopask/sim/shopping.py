"""The shopping scenario (SmartShopper): grocery items on shelves go into a basket, then to a goal area.

World z-up, table at z = 0, metres. Four shelves are steps of different heights side by side (open
above, so that an item can be taken from above); the basket is an open tray on the table; the goal
area is a marked square on the table. Phase 1 carries each item from its shelf into the basket —
bottles to the middle (they stand more safely there), flat and other items to the edges (easier to
take out again); phase 2 carries each from the basket to its own spot in the goal area. Grasps
come from `bopask.grasp` on the items' current simulated poses, minus those whose hand would hit a
shelf or the basket; the hand moves through waypoints above everything.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from bopask.geometry import make_T, transform_points
from bopask.grasp.api import GraspConfig, object_grasps
from bopask.grasp.gripper import FRANKA_HAND, Gripper, gripper_boxes
from bopask.grasp.types import Grasp
from bopask.io.models import ModelInfo, ObjectModel
from bopask.scene import Layout, SceneObject
from bopask.sim import hand
from bopask.sim.build import build_scene
from bopask.sim.config import SimConfig
from bopask.sim.mjcf import Fixture
from bopask.sim.place import carry_and_release
from bopask.sim.scene import SimScene, Unreachable, body_pose, highest_top_m, posed_vertices
from bopask.synth.catalogue import CATALOGUE
from bopask.synth.meshes import make_model

SHELF_HEIGHTS_M = (0.04, 0.08, 0.12, 0.16)  # step tops, side by side along y
SHELF_SIZE_M = (0.20, 0.16)  # (x, y) of each step
SHELF_X_M = 0.0
BASKET_CENTER_M = (0.40, 0.0)
BASKET_INNER_M = (0.30, 0.22)  # inner (x, y)
BASKET_WALL_M = (0.01, 0.06)  # (thickness, height)
BASKET_FLOOR_M = 0.01
GOAL_CENTER_M = (0.05, 0.50)
GOAL_SIZE_M = 0.36
EDGE_GAP_M = 0.035  # item to basket wall at an edge slot: room for a finger and its clearance
FINGER_ROOM_M = 0.02  # edge items to the +y wall: a finger (12 mm) closing along y still fits
CARRY_CLEARANCE_M = 0.05  # carried item's bottom above every top on the way
TIPPED_DEG = 30.0  # an item tilted more than this is not standing where it was put

# Catalogue names by role; all fit the 8 cm stroke from above.
BOTTLES = ("ketchup bottle", "water bottle", "mustard bottle")
FLAT = ("tea box",)
OTHER = ("soup can", "jam jar")


@dataclass(frozen=True)
class ItemOutcome:
    """One item's two carries. `success`: standing in the basket after phase 1, then in the goal area."""

    name: str
    role: str  # "bottle" (middle of the basket), "flat" or "other" (edges)
    shelf: int
    in_basket: bool
    at_goal: bool
    success: bool

    def to_json(self) -> dict:
        return asdict(self)


def _catalogue_model(obj_id: int, name: str) -> ObjectModel:
    item = next(it for it in CATALOGUE if it.name == name)
    m = make_model(obj_id, item)
    v = m.vertices_m
    return ObjectModel(obj_id, v, m.faces, ModelInfo(obj_id, float(np.linalg.norm(np.ptp(v, 0))), v.min(0), np.ptp(v, 0)))


def choose_items(seed: int, n_items: int = 3) -> list[tuple[str, str]]:
    """(catalogue name, role) of n_items (1–4): one bottle, one flat item, then others, drawn with seed."""
    rng = np.random.default_rng(seed)
    pools = [("bottle", BOTTLES), ("flat", FLAT), ("other", OTHER), ("bottle", BOTTLES)]
    out: list[tuple[str, str]] = []
    for role, pool in pools[:n_items]:
        left = [p for p in pool if p not in [n for n, _ in out]]
        out.append((str(left[rng.integers(len(left))]), role))
    return out


def fixtures() -> tuple[Fixture, ...]:
    """Shelves, basket (floor and four walls) and the goal area (not solid)."""
    out = []
    n = len(SHELF_HEIGHTS_M)
    for k, h in enumerate(SHELF_HEIGHTS_M):
        y = (k - (n - 1) / 2) * SHELF_SIZE_M[1]
        out.append(Fixture(f"shelf{k}", np.array([SHELF_X_M, y, h / 2]),
                           np.array([SHELF_SIZE_M[0] / 2, SHELF_SIZE_M[1] / 2, h / 2]), rgba="0.55 0.4 0.3 1"))
    (bx, by), (ix, iy), (t, wh) = BASKET_CENTER_M, BASKET_INNER_M, BASKET_WALL_M
    green = "0.2 0.6 0.3 1"
    out.append(Fixture("basket_floor", np.array([bx, by, BASKET_FLOOR_M / 2]),
                       np.array([ix / 2 + t, iy / 2 + t, BASKET_FLOOR_M / 2]), rgba=green))
    for sx in (-1, 1):
        out.append(Fixture(f"basket_wall_x{sx:+d}", np.array([bx + sx * (ix / 2 + t / 2), by, wh / 2]),
                           np.array([t / 2, iy / 2 + t, wh / 2]), rgba=green))
    for sy in (-1, 1):
        out.append(Fixture(f"basket_wall_y{sy:+d}", np.array([bx, by + sy * (iy / 2 + t / 2), wh / 2]),
                           np.array([ix / 2, t / 2, wh / 2]), rgba=green))
    out.append(Fixture("goal_area", np.array([*GOAL_CENTER_M, 0.0005]),
                       np.array([GOAL_SIZE_M / 2, GOAL_SIZE_M / 2, 0.0005]), solid=False, rgba="0.2 0.3 0.9 0.5"))
    return tuple(out)


def shopping_layout(seed: int, n_items: int = 3) -> tuple[Layout, list[str], list[int]]:
    """The items upright on distinct shelves (drawn with seed): (Layout, roles, shelf per item)."""
    rng = np.random.default_rng(seed)
    items = choose_items(seed, n_items)
    shelves = rng.permutation(len(SHELF_HEIGHTS_M))[:len(items)]
    objs = []
    for k, ((name, _), s) in enumerate(zip(items, shelves, strict=True)):
        model = _catalogue_model(k + 1, name)
        y = (int(s) - (len(SHELF_HEIGHTS_M) - 1) / 2) * SHELF_SIZE_M[1]
        z = SHELF_HEIGHTS_M[s] - float(model.vertices_m[:, 2].min())
        objs.append(SceneObject(k + 1, k, make_T(np.eye(3), [SHELF_X_M, y, z]), model, label=name))
    return Layout(f"shopping/{seed:06d}", objs, []), [r for _, r in items], [int(s) for s in shelves]


def basket_slots(layout: Layout, roles: list[str]) -> np.ndarray:
    """Where each item's bottom centre goes in the basket (N, 2) [m]: bottles along the middle (x) from
    the −y wall, 0.08 apart; the rest against the ±x walls (EDGE_GAP_M from them), alternating, from the
    +y wall. The two ends keep a wide item (a 13 cm tea box does not fit beside a middle bottle in x)
    and a hand's palm, which spans 20 cm along its closing axis above the grasped item, off the bottles."""
    (bx, by), (ix, iy) = BASKET_CENTER_M, BASKET_INNER_M
    half = np.stack([np.ptp(o.vertices_world()[:, :2], 0) / 2 for o in layout.objects])
    out = np.zeros((len(roles), 2))
    bottle = edge = 0
    for i, r in enumerate(roles):
        if r == "bottle":
            out[i] = [bx, by - iy / 2 + half[i, 1] + bottle * 0.08]
            bottle += 1
            continue
        side = 1 if edge % 2 == 0 else -1
        out[i] = [bx + side * (ix / 2 - EDGE_GAP_M - half[i, 0]), by + iy / 2 - FINGER_ROOM_M - half[i, 1] - (edge // 2) * 0.08]
        edge += 1
    return out


def goal_slots(n: int) -> np.ndarray:
    """Spots (n, 2) [m] evenly spaced along the goal area's middle row (x)."""
    xs = (np.arange(n) - (n - 1) / 2) * (GOAL_SIZE_M / max(n, 1))
    return np.stack([GOAL_CENTER_M[0] + xs, np.full(n, GOAL_CENTER_M[1])], axis=1)


def hits_fixtures(grasp: Grasp, scene: SimScene, gripper: Gripper = FRANKA_HAND, samples: int = 5,
                  skip: int | None = None) -> bool:
    """Whether the open hand at the grasp or at its pre-grasp stand-off overlaps a solid fixture (and,
    with `skip`, the bounding box of an object other than Layout.objects[skip] as it lies now): each
    gripper box (fingers, palm, corridor) sampled on a samples³ grid against those boxes."""
    boxes = [(f.center_world, f.half_size_m) for f in scene.fixtures if f.solid]
    if skip is not None:
        for i in range(len(scene.object_body_ids)):
            if i != skip:
                v = posed_vertices(scene, i)
                boxes.append(((v.min(0) + v.max(0)) / 2, np.ptp(v, 0) / 2))
    c, h = gripper_boxes(np.array([gripper.opening_m(grasp.width_m)]), gripper)
    g = np.linspace(-1.0, 1.0, samples)
    grid = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    pts = (c[0][:, None] + grid[None] * h[0][:, None]).reshape(-1, 3)
    T = grasp.T_world_from_grasp
    for back in (0.0, scene.cfg.approach_m):
        p = transform_points(T, pts - [0.0, 0.0, back])
        if any(np.any(np.all(np.abs(p - center) < half, axis=1)) for center, half in boxes):
            return True
    return False


def current_layout(scene: SimScene) -> Layout:
    """The scene's layout with every object at its simulated pose now."""

    objs = [SceneObject(o.obj_id, o.gt_idx, body_pose(scene, b), o.model, label=o.label)
            for o, b in zip(scene.layout.objects, scene.object_body_ids, strict=True)]
    return Layout(scene.layout.key, objs, [])


def pick_grasp(scene: SimScene, index: int) -> Grasp | None:
    """The best grasp on object `index` as it lies now whose hand misses every fixture and the other
    objects (a palm over a standing neighbour would push it over)."""

    grasps = object_grasps(current_layout(scene), index, scene.gripper, GraspConfig(top_k=40))
    return next((g for g in grasps if not hits_fixtures(g, scene, scene.gripper, skip=index)), None)


def carry_to(scene: SimScene, index: int, goal_xy: np.ndarray, floor_m: float) -> bool:
    """Grasp object `index` where it lies and set it down with its bottom centre at goal_xy (2,) on
    the support at floor_m [m], over waypoints CARRY_CLEARANCE_M above every top. Returns whether a
    grasp was found and held."""

    g = pick_grasp(scene, index)
    if g is None:
        return False
    v = posed_vertices(scene, index)
    bottom = np.array([*(v[:, :2].min(0) + v[:, :2].max(0)) / 2, v[:, 2].min()])
    safe = highest_top_m(scene, index) + CARRY_CLEARANCE_M
    path = np.array([[*bottom[:2], max(safe, bottom[2])], [*goal_xy, safe],
                     [*goal_xy, floor_m + scene.cfg.release_clearance_m]])
    try:
        return carry_and_release(scene, index, g, path)[0]  # (held, tipped): whether it was held
    except Unreachable:
        return False


def standing_at(scene: SimScene, index: int, lo_xy: np.ndarray, hi_xy: np.ndarray) -> bool:
    """Object `index`'s footprint centre within [lo_xy, hi_xy] (2,) and tilted less than TIPPED_DEG."""

    v = posed_vertices(scene, index)
    c = (v[:, :2].min(0) + v[:, :2].max(0)) / 2
    R0 = scene.layout.objects[index].T_world_from_model[:3, :3]
    R = body_pose(scene, scene.object_body_ids[index])[:3, :3]
    tilt = np.degrees(np.arccos(np.clip((R0[:, 2] @ R[:, 2]), -1.0, 1.0)))
    return bool(np.all(c >= lo_xy) and np.all(c <= hi_xy) and tilt < TIPPED_DEG)


def run_shopping(seed: int = 0, n_items: int = 3, cfg: SimConfig | None = None,
                 gripper: Gripper = FRANKA_HAND) -> list[ItemOutcome]:
    """Both phases of the scenario drawn with seed, in one continuous simulation (see module doc);
    the hand floating or on a Panda arm as cfg.arm says (see `bopask.sim.build.build_scene`)."""
    cfg = cfg or SimConfig()
    layout, roles, shelves = shopping_layout(seed, n_items)
    scene = build_scene(layout, gripper, cfg, fixtures())
    hand.reset(scene)
    hand.step(scene, cfg.settle_s)
    (bx, by), (ix, iy) = BASKET_CENTER_M, BASKET_INNER_M
    b_lo, b_hi = np.array([bx - ix / 2, by - iy / 2]), np.array([bx + ix / 2, by + iy / 2])
    order = sorted(range(len(roles)), key=lambda i: roles[i] != "bottle")  # bottles first: the middle is free
    in_basket = {}
    for i, xy in zip(order, basket_slots(layout, roles)[order], strict=True):
        carry_to(scene, i, xy, BASKET_FLOOR_M)
        in_basket[i] = standing_at(scene, i, b_lo, b_hi)
    at_goal = {}
    g_half = GOAL_SIZE_M / 2
    g_lo, g_hi = np.array(GOAL_CENTER_M) - g_half, np.array(GOAL_CENTER_M) + g_half
    for i, xy in zip(order[::-1], goal_slots(len(order)), strict=True):  # edges first: they come out freely
        carry_to(scene, i, xy, 0.0)
        at_goal[i] = standing_at(scene, i, g_lo, g_hi)
    return [ItemOutcome(layout.objects[i].label or "", roles[i], shelves[i], in_basket[i], at_goal[i],
                        in_basket[i] and at_goal[i]) for i in range(len(roles))]


def summarize_shopping(outcomes: list[ItemOutcome]) -> dict:
    """Success rates (0–1) per phase and overall, and the items."""
    rate = lambda xs: float(np.mean(xs)) if len(xs) else 0.0  # noqa: E731
    return {"items": len(outcomes), "success_rate": rate([o.success for o in outcomes]),
            "basket_rate": rate([o.in_basket for o in outcomes]), "goal_rate": rate([o.at_goal for o in outcomes]),
            "per_item": [o.to_json() for o in outcomes]}
