"""The grasp record shared by samplers, collision checks, the dataset and the simulator."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bopask.geometry import transform_points


@dataclass(frozen=True)
class Grasp:
    """A parallel-jaw grasp in the world frame (SPEC grasp frame; see `bopask.grasp.gripper`)."""

    T_world_from_grasp: np.ndarray  # (4, 4) [m]
    width_m: float  # finger opening at the contacts
    score: float  # higher is better, in [0, 1]
    contacts_world: np.ndarray  # (2, 3) [m]: left (−x) then right (+x) contact

    def in_frame(self, T_frame_from_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(T_frame_from_grasp (4, 4), contacts (2, 3)) in another frame, e.g. a camera."""
        return T_frame_from_world @ self.T_world_from_grasp, transform_points(T_frame_from_world, self.contacts_world)
