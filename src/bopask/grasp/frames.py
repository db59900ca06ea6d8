"""Grasp frames (SPEC: z = approach, x = closing axis, origin between the fingertips), in batches."""

from __future__ import annotations

import numpy as np


def perpendicular(x: np.ndarray) -> np.ndarray:
    """A unit vector (G, 3) perpendicular to each unit vector x (G, 3), chosen continuously."""
    helper = np.where(np.abs(x[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    u = np.cross(x, helper)
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def frames_around_axes(contacts: np.ndarray, n_approaches: int) -> tuple[np.ndarray, np.ndarray]:
    """Grasp frames at every contact pair's midpoint × approach angle about its closing axis.

    contacts: (P, 2, 3) [m], left then right. The closing axis is x = unit(right − left); approaches z
    turn about x in n_approaches equal steps (how deep the hand goes is `closing.close_fingers`' call).
    Returns T_frame_from_grasp (P·n_approaches, 4, 4) and the pair index of each (P·n_approaches,).
    """
    P = len(contacts)
    x = contacts[:, 1] - contacts[:, 0]
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    u = perpendicular(x)
    v = np.cross(x, u)
    phi = 2 * np.pi * np.arange(n_approaches) / n_approaches
    z = np.cos(phi)[None, :, None] * u[:, None] + np.sin(phi)[None, :, None] * v[:, None]  # (P, A, 3)
    xx = np.broadcast_to(x[:, None], z.shape)
    y = np.cross(z, xx)
    T = np.zeros((P, n_approaches, 4, 4))
    T[..., :3, 0] = xx
    T[..., :3, 1] = y
    T[..., :3, 2] = z
    T[..., :3, 3] = contacts.mean(1)[:, None]
    T[..., 3, 3] = 1
    pair = np.broadcast_to(np.arange(P)[:, None], (P, n_approaches))
    return T.reshape(-1, 4, 4), pair.reshape(-1).copy()


def rotation_angle_sym(R_a: np.ndarray, R_b: np.ndarray) -> np.ndarray:
    """Angle [rad] between rotations R_a (3, 3) and each of R_b (G, 3, 3), up to the gripper's 180° turn
    about its approach axis (which swaps the fingers and is the same physical grasp). Returns (G,)."""
    tr = np.einsum("ij,gij->g", R_a, R_b)  # trace(R_aᵀ R_b)
    # Turning R_b by 180° about its own z negates its x and y columns: trace becomes −tr + 2·(z_a·z_b).
    tr_flip = -tr + 2 * np.einsum("i,gi->g", R_a[:, 2], R_b[:, :, 2])
    c = (np.maximum(tr, tr_flip) - 1) / 2
    return np.arccos(np.clip(c, -1, 1))
