"""Symmetric objects: one canonical pose among the GT pose's symmetry-equivalent ones, so that the 8 box
corners a pose question asks for are what the image shows, not an arbitrary turn of a symmetric object.

Among T_cam_from_model · S for S in {identity, models_info's discrete symmetries} × {rotations about
the continuous symmetry axis, if any}, the canonical pose is the one whose rotation is nearest the
camera's axes (largest trace of R_cam_from_model): the model's x, y, z point as much as they can along
the camera's right, down and forward. The corners then keep SPEC's order in that pose's model frame.
An object without symmetries keeps its GT pose exactly.
"""

from __future__ import annotations

import numpy as np

from bopask.geometry import box_corners, make_T, skew, transform_points
from bopask.io.models import ModelInfo


def _best_turn(A: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """The rotation R (3, 3) about unit `axis` maximising trace(A · R), in closed form.

    trace(A R_θ) = cos θ (tr A − aᵀAa) + sin θ tr(A [a]×) + aᵀAa, largest at θ = atan2(·, ·).
    """
    a = axis / np.linalg.norm(axis)
    th = np.arctan2(np.trace(A @ skew(a)), np.trace(A) - a @ A @ a)
    return np.cos(th) * np.eye(3) + np.sin(th) * skew(a) + (1 - np.cos(th)) * np.outer(a, a)


def symmetry_candidates(info: ModelInfo, R_cam_from_model: np.ndarray) -> list[np.ndarray]:
    """Model-frame symmetries (4, 4) [m] to try: identity and the discrete ones, each followed by the best
    turn about the (first) continuous axis for this camera rotation."""
    out = []
    for S in (np.eye(4), *info.symmetries_discrete):
        if info.symmetries_continuous:
            c = info.symmetries_continuous[0]
            o = np.asarray(c["offset_m"], float)
            R = _best_turn(R_cam_from_model @ S[:3, :3], np.asarray(c["axis"], float))
            S = S @ make_T(R, o - R @ o)  # turn about the axis through the offset point
        out.append(S)
    return out


def canonical_pose(T_cam_from_model: np.ndarray, info: ModelInfo) -> np.ndarray:
    """The symmetry-equivalent pose (4, 4) [m] of T_cam_from_model whose rotation is nearest the camera's
    axes; T_cam_from_model itself (same object) when the model has no symmetry."""
    if not info.symmetries_discrete and not info.symmetries_continuous:
        return T_cam_from_model
    cands = [T_cam_from_model @ S for S in symmetry_candidates(info, T_cam_from_model[:3, :3])]
    return cands[int(np.argmax([np.trace(T[:3, :3]) for T in cands]))]


def canonical_corners(T_cam_from_model: np.ndarray, info: ModelInfo) -> np.ndarray:
    """The 8 box corners (8, 3) [m, camera] in SPEC order under the canonical pose (see the module)."""
    corners_model = box_corners(info.bbox_min_m, info.bbox_size_m)
    T = canonical_pose(T_cam_from_model, info)
    if not info.symmetries_continuous:
        S = np.linalg.inv(T_cam_from_model) @ T
        moved = transform_points(S, corners_model)
        perm = np.argmin(np.linalg.norm(moved[:, None] - corners_model[None], axis=2), axis=1)
        if len(set(perm.tolist())) == 8:  # the symmetry maps the box's corners onto its corners
            return transform_points(T_cam_from_model, corners_model[perm])
    return transform_points(T, corners_model)
