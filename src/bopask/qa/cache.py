"""Per-layout results shared by its views: grasps, blockers and paths are computed once in the world
frame and projected into each view."""

from __future__ import annotations

import numpy as np

from bopask.grasp.cache import GraspCache
from bopask.grasp.gripper import FRANKA_HAND
from bopask.grasp.types import Grasp
from bopask.io.models import ModelSet
from bopask.qa.seeds import derive_seed
from bopask.scene import Layout


class LayoutCache:
    """Lazy, memoised grasps / blockers / paths of one layout (seeded from the config seed and layout key);
    `grasp_cache`: where the grasp code keeps what it derives (default: the process's, in memory)."""

    def __init__(self, layout: Layout, seed: int, models: ModelSet | None, grasp_cache: GraspCache | None = None
                 ) -> None:
        self.layout = layout
        self.seed = seed
        self.models = models
        self.grasp_cache = grasp_cache
        self._grasps: dict[int, list[Grasp]] = {}
        self._blockers: dict[int, list[int] | None] = {}
        self._paths: dict[tuple[int, int], np.ndarray | None] = {}
        self._planner = None  # bopask.plan.api.LayoutPlanner, built on the first path

    def grasps(self, i: int) -> list[Grasp]:
        """Collision-free grasps of object i, best first (world frame)."""
        if i not in self._grasps:
            from bopask.grasp.api import object_grasps

            self._grasps[i] = list(object_grasps(self.layout, i, FRANKA_HAND, cache=self.grasp_cache))
        return self._grasps[i]

    def blockers(self, i: int) -> list[int] | None:
        """Object indices to move before object i can be grasped; None when i needs no clearing."""
        if i not in self._blockers:
            from bopask.relations.blockers import blockers_of

            self._blockers[i] = blockers_of(self.layout, i, FRANKA_HAND, self.grasp_cache)
        return self._blockers[i]

    def path(self, i: int, j: int) -> np.ndarray | None:
        """path_world (N, 3) [m] carrying object i to object j, or None."""
        if (i, j) not in self._paths:
            if self._planner is None:
                from bopask.plan.api import LayoutPlanner, PlanConfig

                # One collision world per layout, shared by all its pairs (same paths as plan_path).
                self._planner = LayoutPlanner(self.layout, PlanConfig())
            self._paths[(i, j)] = self._planner.plan(i, j, seed=derive_seed(self.seed, self.layout.key, i, j))
        return self._paths[(i, j)]
