"""Upright boxes of observed objects (captures have no model): the minimum-area rectangle of the points'
footprint on the table, from the table (or the lowest point) to the top."""

from __future__ import annotations

import numpy as np

from bopask.geometry import make_T


def upright_box(points_world: np.ndarray, angle_step_deg: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(T_world_from_box (4, 4), bbox_min (3,), bbox_size (3,)) [m] of points (N, 3) in a z-up world.

    The box frame is the world frame turned about z so that its x runs along the rectangle's long side;
    the box spans z from min(0, lowest point) (objects stand on the table at z = 0) to the highest point.
    """
    p = np.asarray(points_world, float)
    ang = np.deg2rad(np.arange(0.0, 90.0, angle_step_deg))
    c, s = np.cos(ang), np.sin(ang)
    x = p[:, 0:1] * c + p[:, 1:2] * s  # (N, A): coordinates along each candidate axis
    y = -p[:, 0:1] * s + p[:, 1:2] * c
    area = np.ptp(x, axis=0) * np.ptp(y, axis=0)
    a = int(np.argmin(area))
    ex, ey = np.ptp(x[:, a]), np.ptp(y[:, a])
    th = ang[a] + (np.pi / 2 if ey > ex else 0.0)
    R = np.array([[np.cos(th), -np.sin(th), 0.0], [np.sin(th), np.cos(th), 0.0], [0.0, 0.0, 1.0]])
    q = p @ R  # points in the box frame
    lo = q.min(0)
    hi = q.max(0)
    lo[2] = min(0.0, lo[2])
    return make_T(R, np.zeros(3)), lo, hi - lo
