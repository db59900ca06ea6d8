"""A model's 2D answers lifted to 3D: grasp points → a grasp pose, trajectory points → a world path.

Grasp (SPEC keypoints: center = midpoint of the finger bases, then left/right base, left/right tip,
[px]): the closing axis and width come from the two tips' rays met with the horizontal plane
through the grasp origin (the closing axis of a top-down or horizontal grasp is horizontal);
the approach is snapped to top-down or horizontal (the two families grasps come in), whichever is
nearer the lifted base → tip direction; the fingertips' midpoint is put half a finger length
beyond the surface seen at the center pixel, along the approach. (Where along its ray the base
midpoint floats cannot be told from one view: the rays of the five points are nearly parallel.)
Trajectory: each point's ray meets the horizontal plane `height_m` above the table.
"""

from __future__ import annotations

import numpy as np

from bopask.geometry import make_T, pixel_rays, transform_directions, transform_points
from bopask.grasp.gripper import Gripper
from bopask.grasp.types import Grasp

_DEPTH_WINDOW_PX = 2  # median over a (2·2+1)² window: one pixel may be a hole or an edge
_TOP_DOWN_BONUS = 0.2  # cosine margin a horizontal approach must beat top-down by


def depth_at(depth_m: np.ndarray, uv_px: np.ndarray) -> float | None:
    """Median valid depth [m] around pixel uv_px (2,) in depth_m (H, W); None when none is valid."""
    H, W = depth_m.shape
    u, v = int(round(uv_px[0])), int(round(uv_px[1]))
    if not (0 <= u < W and 0 <= v < H):
        return None
    r = _DEPTH_WINDOW_PX
    win = depth_m[max(0, v - r):v + r + 1, max(0, u - r):u + r + 1]
    win = win[np.isfinite(win) & (win > 0)]
    return float(np.median(win)) if len(win) else None


def _unit(v: np.ndarray) -> np.ndarray | None:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-9 else None


def snap_approach(x_world: np.ndarray, guess_cam: np.ndarray, T_world_from_cam: np.ndarray) -> np.ndarray | None:
    """Unit approach (3,) [world] ⟂ x_world: top-down (as far as x allows) or one of the two horizontal
    directions, whichever seen from the camera points most like the image-plane direction guess_cam (3,);
    top-down wins near-ties, as it is both the likelier grasp and the one a horizontal one towards the
    camera looks like."""
    g = _unit(np.array([guess_cam[0], guess_cam[1], 0.0]))
    if g is None:
        return None
    down = np.array([0.0, 0.0, -1.0])
    horiz = _unit(np.cross(x_world, down))
    cands, bonus = [], []
    top = _unit(down - (down @ x_world) * x_world)
    if top is not None:
        cands.append(top)
        bonus.append(_TOP_DOWN_BONUS)
    if horiz is not None:
        cands += [horiz, -horiz]
        bonus += [0.0, 0.0]
    if not cands:
        return None
    R_cam_from_world = T_world_from_cam[:3, :3].T
    seen = [(R_cam_from_world @ c)[:2] for c in cands]
    score = [b + (float(sv @ g[:2]) / max(float(np.linalg.norm(sv)), 1e-9)) for sv, b in zip(seen, bonus, strict=True)]
    return cands[int(np.argmax(score))]


def _tips_at_height(rays_tips_world: np.ndarray, cam_origin: np.ndarray, z_m: float) -> np.ndarray | None:
    """The two tip rays (2, 3) [world directions] met with the plane z = z_m: (2, 3) [m], or None."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (z_m - cam_origin[2]) / rays_tips_world[:, 2]
    if not np.all(np.isfinite(t) & (t > 0)):
        return None
    return cam_origin + t[:, None] * rays_tips_world


def lift_grasp(points_px: np.ndarray, depth_m: np.ndarray, K: np.ndarray, T_world_from_cam: np.ndarray,
               gripper: Gripper) -> Grasp | None:
    """A world Grasp from the 5 keypoints points_px (5, 2) [px] (SPEC order), or None when the center
    has no depth or the points give no closing axis.

    Both families keep the closing axis horizontal, so the tips lie at the grasp origin's height:
    the tip rays met with that horizontal plane give the closing axis and the width.
    """
    pts = np.asarray(points_px, float)
    if pts.shape != (5, 2) or not np.all(np.isfinite(pts)):
        return None
    z_seen = depth_at(depth_m, pts[0])
    if z_seen is None:
        return None
    rays = pixel_rays(K, pts)  # (5, 3), z = 1
    lb, rb, lt, rt = rays[1:] * z_seen
    eye = T_world_from_cam[:3, 3]
    surface_w = transform_points(T_world_from_cam, (rays[0] * z_seen)[None])[0]
    tip_rays_w = transform_directions(T_world_from_cam, rays[3:5])
    tips = _tips_at_height(tip_rays_w, eye, surface_w[2])
    if tips is None or (x_w := _unit(tips[1] - tips[0])) is None:
        return None
    z_w = snap_approach(x_w, (lt + rt) / 2 - (lb + rb) / 2, T_world_from_cam)
    if z_w is None:
        return None
    origin_w = surface_w + z_w * gripper.finger_length_m / 2
    tips = _tips_at_height(tip_rays_w, eye, origin_w[2])
    if tips is None or (x_w := _unit(tips[1] - tips[0])) is None:
        return None
    z_w = _unit(z_w - (z_w @ x_w) * x_w)
    width = float(np.linalg.norm(tips[1] - tips[0]))
    R = np.stack([x_w, np.cross(z_w, x_w), z_w], axis=1)
    half = x_w * width / 2
    return Grasp(make_T(R, origin_w), min(width, gripper.max_width_m), 0.0, np.stack([origin_w - half, origin_w + half]))


def lift_path(points_px: np.ndarray, K: np.ndarray, T_world_from_cam: np.ndarray, height_m: float = 0.20
              ) -> np.ndarray | None:
    """World path (N, 3) [m]: each pixel's ray (points_px (N, 2)) met with the plane z = height_m;
    None when fewer than 2 points or a ray misses the plane (parallel, or behind the camera)."""
    pts = np.asarray(points_px, float)
    if pts.ndim != 2 or len(pts) < 2 or not np.all(np.isfinite(pts)):
        return None
    origin = T_world_from_cam[:3, 3]
    d = transform_directions(T_world_from_cam, pixel_rays(K, pts))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (height_m - origin[2]) / d[:, 2]
    if not np.all(np.isfinite(t) & (t > 0)):
        return None
    return origin + t[:, None] * d
