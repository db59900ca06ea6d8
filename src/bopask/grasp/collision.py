"""Gripper (fingers, palm, approach corridor) against points and the table plane, batched over grasps.

Exact box tests on the points near the grasps: a KD-tree crops the cloud to the gripper's reach, then
every remaining point is moved into every grasp frame in one array operation (chunked to bound memory).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from bopask.grasp.gripper import Gripper, gripper_boxes

CHUNK = 256  # grasps per chunk: CHUNK × points × 3 floats stay well under 100 MB


def gripper_reach_m(gripper: Gripper) -> float:
    """Radius [m] of a sphere about the grasp origin that holds every gripper box."""
    c, h = gripper_boxes(np.array([gripper.max_width_m]), gripper)
    return float(np.linalg.norm(np.abs(c[0]) + h[0], axis=1).max())


def crop_near(points: np.ndarray, T_world_from_grasp: np.ndarray, gripper: Gripper,
              tree: cKDTree | None = None) -> np.ndarray:
    """The points (M, 3) within the gripper's reach of any grasp origin (G, 4, 4)."""
    if len(points) == 0 or len(T_world_from_grasp) == 0:
        return points[:0]
    tree = tree or cKDTree(points)
    hits = tree.query_ball_point(T_world_from_grasp[:, :3, 3], gripper_reach_m(gripper))
    idx = np.unique(np.concatenate([np.asarray(h, np.int64) for h in hits]))
    return points[idx]


def box_hits(T_world_from_grasp: np.ndarray, opening_m: np.ndarray, points: np.ndarray,
             gripper: Gripper, margin_m: float = 0.0) -> np.ndarray:
    """Which gripper boxes (G, 4) bool (BOX_NAMES order) hold at least one of the points (M, 3) [m].

    T_world_from_grasp: (G, 4, 4); opening_m: (G,) finger openings; boxes grow by margin_m on each side.
    """
    G = len(T_world_from_grasp)
    out = np.zeros((G, 4), bool)
    if len(points) == 0 or G == 0:
        return out
    c, h = gripper_boxes(opening_m, gripper)
    h = h + margin_m
    for s in range(0, G, CHUNK):
        T = T_world_from_grasp[s:s + CHUNK]
        local = np.einsum("gji,gmj->gmi", T[:, :3, :3], points[None] - T[:, None, :3, 3])  # (g, M, 3)
        inside = np.all(np.abs(local[:, :, None, :] - c[s:s + CHUNK, None]) <= h[s:s + CHUNK, None], axis=3)
        out[s:s + CHUNK] = inside.any(axis=1)
    return out


def lowest_z(T_world_from_grasp: np.ndarray, opening_m: np.ndarray, gripper: Gripper) -> np.ndarray:
    """World z [m] (G,) of the lowest corner of any gripper box (boxes are convex: a corner is lowest)."""
    c, h = gripper_boxes(opening_m, gripper)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    corners = c[:, :, None, :] + h[:, :, None, :] * signs[None, None]  # (G, 4, 8, 3)
    z = np.einsum("gi,gbki->gbk", T_world_from_grasp[:, 2, :3], corners) + T_world_from_grasp[:, 2, 3, None, None]
    return z.reshape(len(z), -1).min(1)
