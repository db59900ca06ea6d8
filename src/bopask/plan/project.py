"""A world path in a view: camera-frame points and pixels."""

from __future__ import annotations

import numpy as np

from bopask.geometry import transform_points
from bopask.scene import View


def project_path(view: View, path_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(path_cam (N, 3) [m], path_2d (N, 2) [px]) of path_world (N, 3) [m] in the view; NaN behind the camera."""
    path_cam = transform_points(view.T_cam_from_world, path_world)
    return path_cam, view.project_world(path_world)
