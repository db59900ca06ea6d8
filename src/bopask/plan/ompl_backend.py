"""OMPL's RRT and RRTConnect on our collision world: the reference planners of the benchmark.

State space R^3 bounded by the workspace box; validity and motions are decided by the same
`CollisionWorld` (motions by its exact segment test, so both planners answer the same question).
OMPL seeds one process-wide generator: its results repeat across runs only for the first call of a
process (`ompl.util.RNG.setSeed` is honoured once), unlike our RRT.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from bopask.plan.collision import CollisionWorld
from bopask.plan.workspace import Workspace

OmplPlanner = Literal["rrt", "rrtconnect"]


def ompl_plan(world: CollisionWorld, ws: Workspace, start: np.ndarray, goal: np.ndarray, seed: int,
              planner: OmplPlanner = "rrt", *, goal_bias: float = 0.1, step_m: float = 0.05,
              time_limit_s: float = 5.0) -> np.ndarray | None:
    """Raw path (N, 3) [m] from start (3,) to goal (3,) found by OMPL, or None within time_limit_s."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    if ou.RNG.getSeed() != seed:
        ou.RNG.setSeed(seed)  # honoured only before OMPL's first generator exists
    space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    for k in range(3):
        bounds.setLow(k, float(ws.lo[k]))
        bounds.setHigh(k, float(ws.hi[k]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    si = ss.getSpaceInformation()

    def valid(s) -> bool:
        return bool(world.points_free(np.array([[s[0], s[1], s[2]]]))[0])

    class _Motions(ob.MotionValidator):
        def checkMotion(self, s1, s2, *rest) -> bool:
            return bool(world.segments_free(np.array([[s1[0], s1[1], s1[2]]]), np.array([[s2[0], s2[1], s2[2]]]))[0])

    ss.setStateValidityChecker(valid)
    motions = _Motions(si)
    si.setMotionValidator(motions)
    s, g = space.allocState(), space.allocState()
    for k in range(3):
        s[k], g[k] = float(start[k]), float(goal[k])
    ss.setStartAndGoalStates(s, g)
    if planner == "rrt":
        p = og.RRT(si)
        p.setGoalBias(goal_bias)
    else:
        p = og.RRTConnect(si)
    p.setRange(step_m)
    ss.setPlanner(p)
    ss.solve(time_limit_s)
    if not ss.haveExactSolutionPath():
        return None
    path = ss.getSolutionPath()
    return np.array([[path.getState(i)[k] for k in range(3)] for i in range(path.getStateCount())])
