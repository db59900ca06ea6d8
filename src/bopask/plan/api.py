"""Plan a collision-free pick-and-place path between two objects of a layout.

World frame z-up, table at z = 0, metres. The path is that of the moved object's bottom centre: it starts
`lift_m` above the top of the object to move, over the centre of its box, and ends `lift_m` above the top
of the target object, over its centre (raised further when that point is not free). Every object, the named
two included, is an obstacle grown by the clearance and by the moved object's own box (its xy half-extents
and its height, see `bopask.plan.collision`), so that the whole carried object, not just its bottom centre,
keeps the clearance from the others.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from bopask.plan.collision import CollisionWorld
from bopask.plan.ompl_backend import ompl_plan
from bopask.plan.rrt import rrt
from bopask.plan.simplify import simplify_path
from bopask.plan.verify import ObjectClearance
from bopask.plan.workspace import Workspace
from bopask.scene import Layout

Backend = Literal["rrt", "ompl-rrt", "ompl-rrtconnect"]


@dataclass(frozen=True)
class PlanConfig:
    """The planner's parameters (lengths in metres, times in seconds)."""

    clearance_m: float = 0.02  # [m] kept from every object, the cloud and the table
    goal_bias: float = 0.1  # share of samples that are the goal
    bounds_margin_m: float = 0.2  # [m] sampling volume beyond the hull of the object centres (and above the tops)
    rdp_tol_m: float = 0.03  # [m] Ramer-Douglas-Peucker tolerance
    max_iters: int = 20000  # samples before giving up (ours)
    step_m: float = 0.05  # [m] RRT extension length
    lift_m: float = 0.05  # [m] height of the ends above each object's top
    above_frac: float = 0.7  # share of samples drawn above the tallest object (the lift bias)
    voxel_m: float = 0.005  # [m] occupancy-grid cell
    batch: int = 32  # RRT samples tested per vectorised batch
    backend: Backend = "rrt"
    ompl_time_limit_s: float = 5.0
    verify_meshes: bool = True  # drop a path that comes closer than the clearance to a mesh
    shadow_max_m: float = 0.15  # [m] depth-only objects: how far behind them (from the camera) is blocked


class LayoutPlanner:
    """Everything the pairs of one layout share: workspace, object boxes and clearance, and one collision
    world per moved object (its box grows the obstacles)."""

    def __init__(self, layout: Layout, cfg: PlanConfig) -> None:
        self.layout = layout
        self.cfg = cfg
        self.ws = Workspace.from_layout(layout, cfg.bounds_margin_m)
        self.clearance = ObjectClearance(layout)
        self._worlds: dict[int, CollisionWorld] = {}

    def world(self, moved: int) -> CollisionWorld:
        """The collision world of paths that carry object `moved` (built on first use). Every object is an
        obstacle, the named two included, so one world serves every pair that moves it."""
        if moved not in self._worlds:
            lo, hi = self.clearance.lo[moved], self.clearance.hi[moved]
            carried = np.array([*(hi[:2] - lo[:2]) / 2, hi[2] - lo[2]])
            self._worlds[moved] = CollisionWorld.from_layout(
                self.layout, (), self.cfg.clearance_m, bounds=(self.ws.lo, self.ws.hi), voxel_m=self.cfg.voxel_m,
                shadow_max_m=self.cfg.shadow_max_m, carried_m=carried)
        return self._worlds[moved]

    def end_point(self, index: int, moved: int) -> np.ndarray | None:
        """The free point (3,) [m] for object `moved`'s bottom centre over object `index`'s centre
        (`SceneObject.center_world`), lift_m above its top or the lowest free height above that, up to the
        workspace ceiling; None when the whole column is blocked."""
        hi = self.clearance.hi[index]
        z0 = hi[2] + self.cfg.lift_m
        z = np.arange(z0, self.ws.hi[2] + 1e-9, self.cfg.voxel_m) if z0 <= self.ws.hi[2] else np.array([z0])
        c = self.layout.objects[index].center_world()
        col = np.column_stack([np.full_like(z, c[0]), np.full_like(z, c[1]), z])
        free = np.flatnonzero(self.world(moved).points_free(col))
        return col[free[0]] if len(free) else None

    def plan(self, from_index: int, to_index: int, seed: int = 0) -> np.ndarray | None:
        """Simplified free path (K, 3) [m] between the two objects' end points, or None."""
        for i in (from_index, to_index):
            if not 0 <= i < len(self.layout.objects):
                raise IndexError(f"object index {i} out of range: layout {self.layout.key} has "
                                 f"{len(self.layout.objects)} objects")
        start, goal = self.end_point(from_index, from_index), self.end_point(to_index, from_index)
        if start is None or goal is None:
            return None
        path = plan_in_world(self.world(from_index), self.ws, start, goal, self.cfg, seed)
        if path is not None and self.cfg.verify_meshes and not self.clearance.path_clear(path, self.cfg.clearance_m):
            return None  # through a neighbouring mesh or cloud: dropped
        return path


def plan_in_world(world: CollisionWorld, ws: Workspace, start: np.ndarray, goal: np.ndarray, cfg: PlanConfig,
                  seed: int = 0) -> np.ndarray | None:
    """Simplified free path (K, 3) [m] from start (3,) to goal (3,) with the configured backend, or None."""
    if cfg.backend == "rrt":
        raw = rrt(world, ws, start, goal, np.random.default_rng(seed), goal_bias=cfg.goal_bias, step_m=cfg.step_m,
                  max_iters=cfg.max_iters, batch=cfg.batch, above_frac=cfg.above_frac)
    else:
        raw = ompl_plan(world, ws, start, goal, seed, "rrt" if cfg.backend == "ompl-rrt" else "rrtconnect",
                        goal_bias=cfg.goal_bias, step_m=cfg.step_m, time_limit_s=cfg.ompl_time_limit_s)
    if raw is None:
        return None
    return simplify_path(raw, world, cfg.rdp_tol_m)


def plan_path(layout: Layout, from_index: int, to_index: int, cfg: PlanConfig | None = None,
              seed: int = 0) -> np.ndarray | None:
    """Simplified collision-free path_world (N, 3) [m] from above layout.objects[from_index] to above
    layout.objects[to_index], or None when none is found. Deterministic for a seed (backend "rrt")."""
    return LayoutPlanner(layout, cfg or PlanConfig()).plan(from_index, to_index, seed)

