"""Parallel-jaw gripper geometry (Franka Hand by default) and SPEC's grasp frame.

Grasp frame: origin midway between the two fingertips; z = approach (palm → object); x = closing axis.
Left fingertip = origin − x·width/2, right = origin + x·width/2; each finger base = tip − z·finger_length.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from bopask.geometry import project, transform_points

KEYPOINT_NAMES = ("center", "left_base", "right_base", "left_tip", "right_tip")


@dataclass(frozen=True)
class Gripper:
    """Dimensions [m]. Defaults: Franka Hand (panda_hand: fingers mounted 58.4 mm below the flange,
    TCP at 103.4 mm, 80 mm stroke, 20 mm wide finger pads, hand body about 204 × 63 mm)."""

    max_width_m: float = 0.08
    min_width_m: float = 0.0
    finger_length_m: float = 0.045  # finger base (joint) to fingertip/TCP
    finger_thickness_m: float = 0.012  # along the closing axis
    finger_width_m: float = 0.020  # across the closing axis (grasp y)
    palm_depth_m: float = 0.0584  # flange to finger base, along approach
    palm_width_m: float = 0.204  # along the closing axis
    palm_thickness_m: float = 0.063  # along grasp y
    corridor_length_m: float = 0.10  # approach corridor above the palm (flange and last link), along −z
    corridor_width_m: float = 0.09  # its square cross-section (link 7 is about 90 mm across)
    clearance_m: float = 0.005  # extra opening on each side beyond the contacts while approaching

    def spec_json(self) -> dict:
        """The `gripper` object of `bopask grasps --json`."""
        return {k: getattr(self, k) for k in ("max_width_m", "finger_length_m", "finger_thickness_m", "palm_depth_m")}

    def to_json(self) -> dict:
        return asdict(self)

    def opening_m(self, width_m: np.ndarray | float) -> np.ndarray:
        """Finger opening [m] while approaching a grasp of contact width `width_m` (scalar or (G,))."""
        return np.minimum(self.max_width_m, np.asarray(width_m, float) + 2 * self.clearance_m)


BOX_NAMES = ("left_finger", "right_finger", "palm", "corridor")


def gripper_boxes(opening_m: np.ndarray, gripper: Gripper) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned boxes of the gripper in the grasp frame, in BOX_NAMES order, for openings (G,) [m].

    Returns centres (G, 4, 3) and half-extents (G, 4, 3) [m]. Fingers span z ∈ [−finger_length, 0]
    (tips at z = 0), their inner faces at x = ±opening/2; the palm sits behind the finger bases and
    the approach corridor behind the palm.
    """
    o = np.atleast_1d(np.asarray(opening_m, float))
    g = gripper
    L, t, P, C = g.finger_length_m, g.finger_thickness_m, g.palm_depth_m, g.corridor_length_m
    G = len(o)
    c = np.zeros((G, 4, 3))
    h = np.zeros((G, 4, 3))
    c[:, 0] = np.stack([-(o / 2 + t / 2), np.zeros(G), np.full(G, -L / 2)], 1)
    c[:, 1] = np.stack([o / 2 + t / 2, np.zeros(G), np.full(G, -L / 2)], 1)
    c[:, 2] = [0, 0, -L - P / 2]
    c[:, 3] = [0, 0, -L - P - C / 2]
    h[:, 0] = h[:, 1] = [t / 2, g.finger_width_m / 2, L / 2]
    h[:, 2] = [g.palm_width_m / 2, g.palm_thickness_m / 2, P / 2]
    h[:, 3] = [g.corridor_width_m / 2, g.corridor_width_m / 2, C / 2]
    return c, h


FRANKA_HAND = Gripper()


def keypoints_grasp(width_m: float, gripper: Gripper) -> np.ndarray:
    """The 5 keypoints (5, 3) [m] in the grasp frame, in KEYPOINT_NAMES order.

    `center` is the midpoint of the two finger bases (where BOP-Ask's published answers put it).
    """
    h = width_m / 2
    L = gripper.finger_length_m
    left_tip, right_tip = np.array([-h, 0, 0]), np.array([h, 0, 0])
    left_base, right_base = left_tip - [0, 0, L], right_tip - [0, 0, L]
    center = (left_base + right_base) / 2
    return np.stack([center, left_base, right_base, left_tip, right_tip])


def keypoints_2d(T_cam_from_grasp: np.ndarray, width_m: float, K: np.ndarray, gripper: Gripper) -> dict[str, list[float]]:
    """SPEC's `points_2d`: the 5 keypoints projected with K, as {name: [u, v]} [px]."""
    uv = project(transform_points(T_cam_from_grasp, keypoints_grasp(width_m, gripper)), K)
    return {n: [float(u), float(v)] for n, (u, v) in zip(KEYPOINT_NAMES, uv, strict=True)}
