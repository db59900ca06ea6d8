"""Greedy non-maximum suppression of grasps: a grasp is dropped when a better one lies within both
a distance and an angle of it (the angle counting the gripper's 180° turn about its approach as equal)."""

from __future__ import annotations

import numpy as np

from bopask.grasp.frames import rotation_angle_sym


def nms(T: np.ndarray, scores: np.ndarray, distance_m: float, angle_deg: float,
        limit: int | None = None) -> np.ndarray:
    """Indices of the kept grasps, best first. T: (G, 4, 4); scores: (G,); stops after `limit` kept."""
    order = np.argsort(-scores, kind="stable")
    alive = np.ones(len(order), bool)
    kept = []
    pos, rot = T[order, :3, 3], T[order, :3, :3]
    max_angle = np.deg2rad(angle_deg)
    for k in range(len(order)):
        if not alive[k]:
            continue
        kept.append(order[k])
        if limit is not None and len(kept) >= limit:
            break
        rest = np.flatnonzero(alive[k + 1:]) + k + 1
        near = np.linalg.norm(pos[rest] - pos[k], axis=1) < distance_m
        cand = rest[near]
        same = rotation_angle_sym(rot[k], rot[cand]) < max_angle
        alive[cand[same]] = False
    return np.asarray(kept, np.int64)


def suppressed(T_kept: np.ndarray, T: np.ndarray, distance_m: float, angle_deg: float) -> np.ndarray:
    """(G,) bool: which grasps T (G, 4, 4) lie within both distance_m and angle_deg of some kept grasp
    (K, 4, 4), i.e. what `nms` would drop once those are kept."""
    out = np.zeros(len(T), bool)
    max_angle = np.deg2rad(angle_deg)
    for Tk in T_kept:
        near = np.linalg.norm(T[:, :3, 3] - Tk[:3, 3], axis=1) < distance_m
        out[near] |= rotation_angle_sym(Tk[:3, :3], T[near, :3, :3]) < max_angle
    return out
