"""Synthetic cameras: a 640x480-like pinhole sensor looking down at the table from 30–70° elevation."""

from __future__ import annotations

import numpy as np

from bopask.geometry import centred_K, invert_T, make_T

ELEVATION_DEG = (30.0, 70.0)
DISTANCE_M = (0.6, 1.2)
FX_AT_640 = 600.0  # focal length [px] of the 640-pixel-wide sensor; scaled with the width
TARGET_JITTER_M = 0.03


def intrinsics(width: int, height: int) -> np.ndarray:
    """K (3, 3) of the synthetic sensor at width x height [px]."""
    return centred_K(FX_AT_640 * width / 640.0, width, height)


def look_at(eye_world: np.ndarray, target_world: np.ndarray) -> np.ndarray:
    """T_cam_from_world (4, 4) of an OpenCV camera at eye (3,) [m] looking at target (3,), image up = world +z."""
    z = target_world - eye_world
    z = z / np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return invert_T(make_T(np.stack([x, y, z], axis=1), eye_world))


def sample_camera(rng: np.random.Generator, center_world: np.ndarray) -> np.ndarray:
    """T_cam_from_world (4, 4) looking near center_world (3,) [m] from a random azimuth, elevation, distance."""
    el = np.deg2rad(rng.uniform(*ELEVATION_DEG))
    az = rng.uniform(0.0, 2 * np.pi)
    dist = rng.uniform(*DISTANCE_M)
    target = center_world + np.array([*rng.uniform(-TARGET_JITTER_M, TARGET_JITTER_M, 2), 0.0])
    eye = target + dist * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    return look_at(eye, target)
