"""RRT in 3D Cartesian space, as BOP-Ask describes it, grown in vectorised batches.

Each batch draws `batch` samples (a `goal_bias` share of them is the goal itself, the rest from the
workspace with its lift bias), extends the nearest tree node of each by at most `step_m`, keeps the
extensions whose segment is free, and stops as soon as a new node sees the goal along a free segment
(the goal-connect step: one batched segment test per batch, which ends most searches within a few
batches). Deterministic for a seeded generator.
"""

from __future__ import annotations

import numpy as np

from bopask.plan.collision import CollisionWorld
from bopask.plan.workspace import Workspace


def rrt(world: CollisionWorld, ws: Workspace, start: np.ndarray, goal: np.ndarray, rng: np.random.Generator,
        *, goal_bias: float = 0.1, step_m: float = 0.05, max_iters: int = 20000, batch: int = 32,
        above_frac: float = 0.7) -> np.ndarray | None:
    """Raw tree path (N, 3) [m] from start (3,) to goal (3,), both free, or None after max_iters samples."""
    start = np.asarray(start, float)
    goal = np.asarray(goal, float)
    if world.segments_free(start[None], goal[None])[0]:
        return np.stack([start, goal])
    nodes = np.empty((max_iters + batch + 1, 3))
    parent = np.empty(max_iters + batch + 1, np.int64)
    nodes[0], parent[0], n = start, -1, 1
    for _ in range(0, max_iters, batch):
        q = ws.sample(rng, batch, above_frac)
        q[rng.random(batch) < goal_bias] = goal
        x = nodes[:n]
        d2 = (q * q).sum(1)[:, None] - 2.0 * q @ x.T + (x * x).sum(1)[None]  # (batch, n) squared distances
        near = np.argmin(d2, axis=1)
        dist = np.linalg.norm(q - x[near], axis=1)
        ok = dist > 1e-9
        near, q, dist = near[ok], q[ok], dist[ok]
        new = nodes[near] + (q - nodes[near]) * np.minimum(1.0, step_m / dist)[:, None]
        free = world.segments_free(nodes[near], new)
        near, new = near[free], new[free]
        k = len(new)
        nodes[n:n + k], parent[n:n + k] = new, near
        if k:
            sees = np.flatnonzero(world.segments_free(new, np.repeat(goal[None], k, 0)))
            if len(sees):
                return _trace(nodes, parent, n + int(sees[0]), goal)
        n += k
    return None


def _trace(nodes: np.ndarray, parent: np.ndarray, leaf: int, goal: np.ndarray) -> np.ndarray:
    """Root-to-leaf node positions (N, 3), then the goal."""
    chain = [leaf]
    while parent[chain[-1]] >= 0:
        chain.append(int(parent[chain[-1]]))
    return np.concatenate([nodes[chain[::-1]], goal[None]])
