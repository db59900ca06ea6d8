"""The default grasp sampler: antipodal pairs → frames about each closing axis → closed fingers →
force-closure test. Works in whatever frame its points are in (a model frame, so that it can be cached)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from bopask.grasp.antipodal import antipodal_pairs, fibonacci_hemisphere
from bopask.grasp.closing import close_fingers
from bopask.grasp.collision import lowest_z
from bopask.grasp.force_closure import cone_margin
from bopask.grasp.frames import frames_around_axes
from bopask.grasp.gripper import Gripper


@dataclass(frozen=True)
class SamplerParams:
    """Antipodal sampler settings (see `antipodal.antipodal_pairs`); lengths [m]."""

    n_axes: int = 64  # candidate closing axes over the hemisphere
    normal_dot_min: float = 0.95  # |n·g| threshold (SmartShopper's)
    max_side: int = 128  # points paired per side and axis
    pairs_per_axis: int = 8
    average_pair: bool = False  # take each axis' mean good pair instead of several
    n_approaches: int = 12  # approach directions about each closing axis
    min_depth_m: float = 0.004  # fingertips at least this far beyond the contacts' midpoint ...
    max_depth_m: float = 0.02  # ... and at most this far, as deep as the palm allows
    mu: float = 0.5  # friction coefficient of the force-closure test
    min_cone_margin: float = 0.0  # required friction-cone margin (1 − angle / atan μ): slack for normal errors
    min_clearance_m: float = 0.002  # widest pair: the full stroke less this on each side (the tea box's 75 mm)


@dataclass(frozen=True)
class GraspSet:
    """Force-closure grasps in the frame of the sampled points, arrays over G grasps."""

    T_frame_from_grasp: np.ndarray  # (G, 4, 4)
    width_m: np.ndarray  # (G,)
    contacts: np.ndarray  # (G, 2, 3) [m] left, right
    normals: np.ndarray  # (G, 2, 3) unit outward normals at the contacts
    score: np.ndarray  # (G,) antipodality × parallelism × friction-cone margin factor, in [0, 1]

    def __len__(self) -> int:
        return len(self.width_m)

    def take(self, idx: np.ndarray) -> GraspSet:
        return GraspSet(self.T_frame_from_grasp[idx], self.width_m[idx], self.contacts[idx], self.normals[idx],
                        self.score[idx])

    def transformed(self, T_new_from_frame: np.ndarray) -> GraspSet:
        """The same grasps expressed in another frame (T (4, 4))."""
        R, t = T_new_from_frame[:3, :3], T_new_from_frame[:3, 3]
        return GraspSet(T_new_from_frame @ self.T_frame_from_grasp, self.width_m, self.contacts @ R.T + t,
                        self.normals @ R.T, self.score)


def contact_scores(contacts: np.ndarray, normals: np.ndarray, x_axes: np.ndarray, margin: np.ndarray
                   ) -> np.ndarray:
    """Scores (G,) of real contacts (G, 2, 3) with normals (G, 2, 3), closing axes x (G, 3) and friction-cone
    margins (G,): antipodality max(0, −n_l·n_r) × parallelism max(0, d̂·x) × (1 + margin)/2."""
    d = contacts[:, 1] - contacts[:, 0]
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    anti = np.clip(-np.einsum("gi,gi->g", normals[:, 0], normals[:, 1]), 0, 1)
    par = np.clip(np.einsum("gi,gi->g", d, x_axes), 0, 1)
    return anti * par * (1 + np.clip(margin, 0, 1)) / 2


def edge_flags(points: np.ndarray, normals: np.ndarray, radius_m: float, angle_deg: float) -> np.ndarray:
    """(N,) bool: points (N, 3) [m] with a neighbour within radius_m whose unit normal (N, 3) turns more
    than angle_deg from theirs (neighbours facing the opposite way, across a thin wall, do not count)."""
    if len(points) == 0:
        return np.zeros(0, bool)
    pairs = cKDTree(points).query_pairs(radius_m, output_type="ndarray")
    dots = np.einsum("ij,ij->i", normals[pairs[:, 0]], normals[pairs[:, 1]])
    turned = pairs[(dots > -0.5) & (dots < np.cos(np.deg2rad(angle_deg)))]
    out = np.zeros(len(points), bool)
    out[turned.ravel()] = True
    return out


def sample_grasps(points: np.ndarray, normals: np.ndarray, gripper: Gripper, params: SamplerParams,
                  rng: np.random.Generator, pair_points: np.ndarray | None = None,
                  check_normals: np.ndarray | None = None, edge_points: np.ndarray | None = None,
                  floor_z_m: float | None = None) -> GraspSet:
    """Force-closure, self-collision-free grasps on one object.

    points, normals: (N, 3) [m] and unit outward normals of the object (what the fingers close on);
    pair_points: optional (N,) bool, the points allowed as sampled contacts (default all);
    check_normals: optional (N, 3) finer-scale normals the contacts must also pass the cone test with;
    edge_points: optional (N,) bool, points at an edge, where no finger may make contact;
    floor_z_m: optional height [m] (points in a z-up frame) that no part of the gripper may go below (the
    table): each hand moves in no deeper than keeps it above, so that a low object is pinched near its base.
    """
    sel = np.ones(len(points), bool) if pair_points is None else pair_points
    pairs, _, _ = antipodal_pairs(points[sel], normals[sel], fibonacci_hemisphere(params.n_axes),
                                  gripper.min_width_m, gripper.max_width_m - 2 * params.min_clearance_m, rng,
                                  params.normal_dot_min, params.max_side, params.pairs_per_axis,
                                  average=params.average_pair)
    T, pair = frames_around_axes(pairs, params.n_approaches)
    width0 = np.linalg.norm(pairs[:, 1] - pairs[:, 0], axis=1)[pair]
    max_depth: float | np.ndarray = params.max_depth_m
    if floor_z_m is not None and len(T):
        # Moving in by d along the approach z lowers the gripper's lowest corner by d·(−z_z).
        down = -T[:, 2, 2]
        room = lowest_z(T, gripper.opening_m(width0), gripper) - floor_z_m
        max_depth = np.where(down > 1e-6, room / np.maximum(down, 1e-6), params.max_depth_m)
        max_depth = np.minimum(params.max_depth_m, max_depth)
        keep = np.flatnonzero(max_depth >= params.min_depth_m)
        T, pair, width0, max_depth = T[keep], pair[keep], width0[keep], max_depth[keep]
    cl = close_fingers(T, gripper.opening_m(width0), points, normals, gripper, params.min_depth_m,
                      max_depth, check_normals, edge_points)
    # Every normal of both contact patches must lie in its friction cone: an edge contact fails.
    margin = cone_margin(cl.cone_cos, params.mu)
    score = contact_scores(cl.contacts, cl.normals, cl.T_frame_from_grasp[:, :3, 0], margin)
    keep = np.flatnonzero(cl.ok & (margin >= params.min_cone_margin) & (score > 0))
    return GraspSet(cl.T_frame_from_grasp[keep], cl.width_m[keep], cl.contacts[keep], cl.normals[keep],
                    score[keep])
