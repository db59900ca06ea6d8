"""Motion profiles of the simulated hand, pure numpy: how a move's duration follows from its length
and peak speed, and the positions it passes through, one per physics step."""

from __future__ import annotations

import numpy as np

MIN_MOVE_S = 0.2  # no move is shorter: the hand and the arm's servos keep up


def cosine_ease(phase_rad: np.ndarray) -> np.ndarray:
    """Fraction (T,) of a move done at phases (T,) [rad] from 0 (start) to π (end), time × π / duration:
    the cosine profile, zero speed at both ends, peak speed π/2 × the mean."""
    return (1 - np.cos(phase_rad)) / 2


def cosine_duration_s(distance: float, peak_speed: float, min_duration_s: float = MIN_MOVE_S) -> float:
    """Duration [s] of a `cosine_ease` move over `distance` (m or rad) whose peak speed is `peak_speed`
    (m/s or rad/s): the cosine profile peaks at π/2 × the mean speed, so the time is stretched by π/2."""
    return max(min_duration_s, np.pi / 2 * distance / peak_speed)


def along_polyline(points_world: np.ndarray, duration_s: float, dt_s: float) -> np.ndarray:
    """Positions (S, 3) [m] along the polyline points_world (K, 3), one per dt_s [s], with a cosine
    speed profile over its arc length (zero speed at both ends), arriving after duration_s [s]."""
    pts = np.asarray(points_world, float)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    t = np.linspace(0.0, 1.0, max(2, round(duration_s / dt_s)) + 1)[1:]
    s = arc[-1] * cosine_ease(np.pi * t)
    if arc[-1] <= 0:
        return np.repeat(pts[-1:], len(t), axis=0)
    return np.stack([np.interp(s, arc, pts[:, k]) for k in range(3)], axis=1)


def shake_positions(p0: np.ndarray, amplitude_m: float, hz: float, cycles: int, dt_s: float) -> np.ndarray:
    """Hand positions (S, 3) [m]: sinusoidal shakes along world x, then y, then z, around p0 (3,)."""
    t = np.arange(1, round(cycles / hz / dt_s) + 1) * dt_s
    offset = amplitude_m * np.sin(2 * np.pi * hz * t)
    return np.concatenate([p0 + offset[:, None] * axis for axis in np.eye(3)])
