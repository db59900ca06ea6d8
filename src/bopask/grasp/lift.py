"""A grasp answer's 5 keypoints lifted to 3D: a grasp pose, on the object's known surface or from depth.

SPEC keypoints: center = midpoint of the finger bases, then left/right base, left/right tip, [px]. The
gripper's geometry is known (fingers finger_length_m long, parallel, tips ±width/2 along the closing
axis x, bases −z·finger_length behind them), so at a given depth the 5 points fix the pose: the base →
tip direction in the image and its foreshortening give the approach z (up to the sign of its component
along the view ray), the left → right tip direction and z ⟂ x give the closing axis, and the tips'
spread the width. Both signs are fitted to the 5 points by least squares (full perspective: the nearer
finger looks longer, which is what tells them apart); the depth of the grasp origin is the surface seen
between the tips plus half the width (the origin lies inside the object, between the two contacts). A
physically impossible solution (a finger base under the table, an approach from below) is dropped; of
the rest the better fit wins, a near tie the more downward approach (the likelier grasp).
`lifts_back` tells whether a grasp's own whole-pixel keypoints come back to it (the question builder
asks only such grasps: an answer that does not fix its grasp cannot be executed as meant).
"""

from __future__ import annotations

import numpy as np
import open3d as o3d
from scipy.optimize import least_squares
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from bopask.geometry import invert_T, make_T, pixel_rays, project, transform_points
from bopask.grasp.gripper import Gripper, keypoints_grasp
from bopask.grasp.types import Grasp
from bopask.scene import SceneObject

_DEPTH_WINDOW_PX = 2  # a (2·2+1)² window: one pixel may be a hole or an edge
_NEAR_PERCENTILE = 20  # the grasped part lies in front of what the window also sees past a thin neck
_DEPTH_ITERS = 3  # origin depth ↔ width: the depth depends on the fitted width, which scales with it
_TIE_PX = 0.05  # fits this close [px] (below pixel rounding) are a tie, won by the more downward approach
_MAX_UP = 0.25  # an approach rising more steeply than this (world z of the unit approach) is not reachable
_SLIDE = 0.15  # a known surface moves the grasp along its view ray by up to this share of its depth
_SLIDE_STEPS = 301  # scales tried over that range (0.1% of the depth apart: sub-millimetre at 1 m)
_PAD_SAMPLES = 11  # points along each finger pad
_TIE_PULL = 0.05  # weight [1] of the seen depth against the pads' fit: 1 mm of pad gap per 2 cm of slide
_PAD_TIE_M2 = 1e-6  # pad fits this close [m²] are a tie, won by the better point fit
_INSIDE_M2 = 1e-4  # a hand point inside the object weighs like a 10 mm pad gap
_PALM_INSET_M = 0.005  # the palm points sampled this far behind the finger bases [m]
_CLOUD_RAY_M = 0.004  # cloud points this close to a ray [m] are where it meets the surface


def depth_at(depth_m: np.ndarray, uv_px: np.ndarray, mask: np.ndarray | None = None) -> float | None:
    """Near-side depth [m] around pixel uv_px (2,) in depth_m (H, W): the 20th percentile of the valid
    depths of a (2·2+1)² window (within `mask` (H, W) bool when given; the mask's median when the
    window holds none of it); None when nothing is valid."""
    H, W = depth_m.shape
    u, v = int(round(uv_px[0])), int(round(uv_px[1]))
    valid = np.isfinite(depth_m) & (depth_m > 0)
    if mask is not None:
        valid &= mask
    r = _DEPTH_WINDOW_PX
    win = (slice(max(0, v - r), max(0, v + r + 1)), slice(max(0, u - r), max(0, u + r + 1)))
    near = depth_m[win][valid[win]]
    if len(near):
        return float(np.percentile(near, _NEAR_PERCENTILE))
    if mask is not None and valid.any():
        return float(np.median(depth_m[valid]))
    return None


def _unit(v: np.ndarray) -> np.ndarray | None:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-9 else None


def _frame(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Rotation (3, 3) with columns x, z × x, z (SPEC grasp frame) from unit z and x (made ⟂ z)."""
    x = x - (x @ z) * z
    x = x / np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def initial_grasps(uv_px: np.ndarray, K: np.ndarray, depth_origin_m: float, gripper: Gripper
                   ) -> list[tuple[np.ndarray, float]]:
    """The two mirror guesses [(T_cam_from_grasp (4, 4), width_m)] of keypoints uv_px (5, 2) [px] whose
    origin (tips' midpoint) lies depth_origin_m [m] from the camera (weak perspective at that depth)."""
    n = pixel_rays(K, uv_px)[:, :2]  # normalised image coordinates (5, 2)
    s = depth_origin_m
    finger = ((n[3] - n[1]) + (n[4] - n[2])) / 2 * s / gripper.finger_length_m  # z's image-plane part
    if (r := float(np.linalg.norm(finger))) > 1.0:
        finger /= r  # drawn longer than a finger can look at this depth: taken as seen side-on
    z_depth = float(np.sqrt(max(0.0, 1.0 - finger @ finger)))
    h = _unit(n[4] - n[3])
    if h is None:
        return []
    out = []
    for sign in (1.0, -1.0):
        z = np.array([*finger, sign * z_depth])
        x = np.array([*h, 0.0]) if z_depth < 1e-6 else np.array([*h, -(h @ finger) / (sign * z_depth)])
        if _unit(z) is None or _unit(x - (x @ z) * z) is None:
            continue
        R = _frame(_unit(x), _unit(z))
        origin = np.array([*(n[3] + n[4]) / 2, 1.0]) * s
        width = float(np.linalg.norm(n[4] - n[3]) * s / max(np.linalg.norm(R[:2, 0]), 1e-3))
        out.append((make_T(R, origin), width))
    return out


def fit_grasp(uv_px: np.ndarray, K: np.ndarray, T0_cam_from_grasp: np.ndarray, width0_m: float,
              gripper: Gripper) -> tuple[np.ndarray, float, float]:
    """Least-squares refinement of a grasp to its 5 keypoints uv_px (5, 2) [px] at the guess's depth
    (the depth is held: one view does not fix it). Returns (T_cam_from_grasp, width_m, rms_px); rms_px is
    inf, and the guess returned, when the guess projects no finite points (a keypoint in the camera's plane)."""
    R0, o0 = T0_cam_from_grasp[:3, :3], T0_cam_from_grasp[:3, 3]

    def pose(p: np.ndarray) -> tuple[np.ndarray, float]:
        R = Rotation.from_rotvec(p[2:5]).as_matrix() @ R0
        origin = np.array([o0[0] / o0[2] + p[0], o0[1] / o0[2] + p[1], 1.0]) * o0[2]
        return make_T(R, origin), width0_m * float(np.exp(p[5]))

    def residual(p: np.ndarray) -> np.ndarray:
        T, w = pose(p)
        return (project(transform_points(T, keypoints_grasp(w, gripper)), K) - uv_px).ravel()

    with np.errstate(divide="ignore", invalid="ignore"):  # the check itself divides by that depth
        finite = bool(np.all(np.isfinite(residual(np.zeros(6)))))
    if not finite:
        return T0_cam_from_grasp, width0_m, float("inf")
    res = least_squares(residual, np.zeros(6), method="lm", max_nfev=200)
    T, w = pose(res.x)
    return T, w, float(np.sqrt(np.mean(res.fun.reshape(5, 2) ** 2) * 2))


def plausible(T_world_from_grasp: np.ndarray, gripper: Gripper) -> bool:
    """Reachable from above the table: the finger bases above it and the approach not steeply upward."""
    T = T_world_from_grasp
    bases_z = T[2, 3] - gripper.finger_length_m * T[2, 2]
    return bool(bases_z > 0.0 and T[2, 2] <= _MAX_UP)


def _mirror_fits(pts: np.ndarray, K: np.ndarray, seen_m: float, gripper: Gripper
                 ) -> list[tuple[float, np.ndarray, float]]:
    """(rms [px], T_cam_from_grasp (4, 4), width_m) of each of the two mirror solutions of keypoints pts
    (5, 2) [px] whose origin lies half the width behind the surface seen at seen_m [m] (z-depth)."""
    fits = []
    for k in range(2):
        width = 0.0
        for _ in range(_DEPTH_ITERS):
            guesses = initial_grasps(pts, K, seen_m + width / 2, gripper)
            if len(guesses) <= k:
                break
            T_cg, width, rms = fit_grasp(pts, K, *guesses[k], gripper)
            if not np.isfinite(rms):
                break
        else:
            fits.append((rms, T_cg, width))
    return fits


def _as_grasp(T_wg: np.ndarray, width: float, gripper: Gripper) -> Grasp:
    x, o = T_wg[:3, 0], T_wg[:3, 3]
    return Grasp(T_wg, min(width, gripper.max_width_m), 0.0, np.stack([o - x * width / 2, o + x * width / 2]))


def _valid_points(points_px: np.ndarray) -> np.ndarray | None:
    pts = np.asarray(points_px, float)
    return pts if pts.shape == (5, 2) and np.all(np.isfinite(pts)) else None


def lift_grasp(points_px: np.ndarray, depth_m: np.ndarray, K: np.ndarray, T_world_from_cam: np.ndarray,
               gripper: Gripper, object_mask: np.ndarray | None = None) -> Grasp | None:
    """A world Grasp from the 5 keypoints points_px (5, 2) [px] (SPEC order) and a depth image (the
    fallback for objects without a known surface), or None when the tips' midpoint has no depth, the
    points give no closing axis or no reachable pose fits them. object_mask (H, W) bool, the grasped
    object's visible pixels, keeps an occluder's depth out."""
    pts = _valid_points(points_px)
    if pts is None:
        return None
    seen = depth_at(depth_m, (pts[3] + pts[4]) / 2, object_mask)
    if seen is None:
        return None
    fits = [(rms, T_world_from_cam @ T_cg, w) for rms, T_cg, w in _mirror_fits(pts, K, seen, gripper)]
    fits = [f for f in fits if plausible(f[1], gripper)]
    if not fits:
        return None
    best_rms = min(f[0] for f in fits)
    _, T_wg, width = min((f for f in fits if f[0] <= best_rms + _TIE_PX), key=lambda f: f[1][2, 2])
    return _as_grasp(T_wg, width, gripper)


class ObjectSurface:
    """The surface of a known object in the world frame: its mesh under its pose (BOP), or its observed
    cloud (capture), for ray hits and distances [m]."""

    def __init__(self, obj: SceneObject) -> None:
        self.mesh = obj.model is not None
        if self.mesh:
            self._scene = o3d.t.geometry.RaycastingScene()
            self._scene.add_triangles(o3d.core.Tensor(obj.vertices_world().astype(np.float32)),
                                      o3d.core.Tensor(np.asarray(obj.model.faces, np.uint32)))
        else:
            self._points = np.asarray(obj.points_world, float)
            self._tree = cKDTree(self._points)

    def distance(self, points_world: np.ndarray) -> np.ndarray:
        """Unsigned distance (N,) [m] of points (N, 3) [m] to the surface."""
        if self.mesh:
            return self._scene.compute_distance(o3d.core.Tensor(points_world.astype(np.float32))).numpy().astype(float)
        return self._tree.query(points_world)[0]

    def inside(self, points_world: np.ndarray) -> np.ndarray:
        """(N,) bool: points (N, 3) [m] inside the mesh (ray parity); a cloud bounds no volume: all False."""
        if not self.mesh:
            return np.zeros(len(points_world), bool)
        return self._scene.compute_occupancy(o3d.core.Tensor(points_world.astype(np.float32))).numpy() > 0.5

    def first_hit(self, origin_world: np.ndarray, dir_world: np.ndarray) -> float | None:
        """Distance [m] along the unit ray origin + t·dir (3,) to where it first meets the surface (cloud:
        the nearest of the points within _CLOUD_RAY_M of the ray); None when it misses."""
        if self.mesh:
            ray = o3d.core.Tensor(np.concatenate([origin_world, dir_world])[None].astype(np.float32))
            t = float(self._scene.cast_rays(ray)["t_hit"].numpy()[0])
            return t if np.isfinite(t) else None
        rel = self._points - origin_world
        t = rel @ dir_world
        near = (t > 0) & (np.linalg.norm(rel - t[:, None] * dir_world, axis=1) < _CLOUD_RAY_M)
        return float(np.percentile(t[near], _NEAR_PERCENTILE)) if near.any() else None


def _pad_gaps(surface: ObjectSurface, T_world_from_grasp: np.ndarray, origins_world: np.ndarray,
              widths_m: np.ndarray, gripper: Gripper) -> np.ndarray:
    """Fit (L,) [m²] of L placements of the grasp's orientation T (4, 4) at origins_world (L, 3) [m] with
    widths widths_m (L,): the squared distances of the two finger pads to the surface, summed (each pad is
    the inner face's centre line from the tip back along −z over the finger length, and touches the
    surface where it comes nearest), plus _INSIDE_M2 per point of the fingers' and palm's bodies that
    lies inside the object (a hand cannot be in the object: this tells a grasp from its mirror image)."""
    T, origins = T_world_from_grasp, origins_world
    t = np.linspace(0.0, gripper.finger_length_m, _PAD_SAMPLES)
    x, y, z = T[:3, 0], T[:3, 1], T[:3, 2]
    half = widths_m[:, None, None, None] / 2
    sign = np.array([-1.0, 1.0])[None, :, None, None]
    pads = origins[:, None, None, :] + sign * half * x - t[None, None, :, None] * z  # (L, 2, P, 3)
    d = surface.distance(pads.reshape(-1, 3)).reshape(pads.shape[:3]).min(-1)  # (L, 2)
    fingers = pads + sign * (gripper.finger_thickness_m / 2) * x  # the fingers' centre lines
    palm_uv = np.stack(np.meshgrid(np.linspace(-0.5, 0.5, 7) * gripper.palm_width_m,
                                   np.linspace(-0.5, 0.5, 3) * gripper.palm_thickness_m), -1).reshape(-1, 2)
    palm = (origins[:, None, :] - (gripper.finger_length_m + _PALM_INSET_M) * z
            + palm_uv[:, :1] * x + palm_uv[:, 1:] * y)  # (L, 21, 3): the palm's face behind the fingers
    body = np.concatenate([fingers.reshape(len(origins), -1, 3), palm], axis=1)
    n_in = surface.inside(body.reshape(-1, 3)).reshape(body.shape[:2]).sum(-1)
    return (d ** 2).sum(-1) + _INSIDE_M2 * n_in


def lift_grasp_on_object(points_px: np.ndarray, K: np.ndarray, T_world_from_cam: np.ndarray, gripper: Gripper,
                         obj: SceneObject) -> Grasp | None:
    """A world Grasp from the 5 keypoints points_px (5, 2) [px] on a known object: its surface (mesh under
    its pose, or observed cloud) instead of a depth image. The pixels fix the grasp across the view ray;
    along it, each mirror solution is slid (origin and width scaling together, as the points stay put) to
    where both finger pads touch the surface, within _SLIDE of the depth the surface seen between the tips
    suggests, a slight pull towards that depth breaking ties on flat faces; the reachable solution whose
    pads fit best (then whose points fit best) wins. None when no reachable pose fits."""
    pts = _valid_points(points_px)
    if pts is None:
        return None
    surface = ObjectSurface(obj)
    origin_w = T_world_from_cam[:3, 3]
    ray_cam = pixel_rays(K, ((pts[3] + pts[4]) / 2)[None])[0]
    dir_w = T_world_from_cam[:3, :3] @ (ray_cam / np.linalg.norm(ray_cam))
    t_hit = surface.first_hit(origin_w, dir_w)
    if t_hit is None:  # the tips' midpoint beside the object: the depth of its nearest part
        near = transform_points(invert_T(T_world_from_cam), obj.vertices_world())[:, 2]
        seen = float(np.percentile(near, _NEAR_PERCENTILE))
    else:
        seen = t_hit / float(np.linalg.norm(ray_cam))
    lam = np.linspace(1 - _SLIDE, 1 + _SLIDE, _SLIDE_STEPS)
    best = None  # (pad cost [m²], rms [px], T_world_from_grasp, width)
    for _, T_cg, width in _mirror_fits(pts, K, seen, gripper):
        o_cam = T_cg[:3, 3]
        origins_w = transform_points(T_world_from_cam, lam[:, None] * o_cam)
        T_wg = T_world_from_cam @ T_cg
        cost = _pad_gaps(surface, T_wg, origins_w, width * lam, gripper)
        cost = cost + (_TIE_PULL * (lam - 1) * o_cam[2]) ** 2
        k = int(np.argmin(cost))
        T0 = T_cg.copy()
        T0[:3, 3] = o_cam * lam[k]
        T_cg2, w2, rms = fit_grasp(pts, K, T0, width * lam[k], gripper)
        T_wg2 = T_world_from_cam @ T_cg2
        if not np.isfinite(rms) or not plausible(T_wg2, gripper):
            continue
        pad = float(_pad_gaps(surface, T_wg2, T_wg2[None, :3, 3], np.array([w2]), gripper)[0])
        cand = (pad, rms, T_wg2, w2)
        if best is None or (cand[0], cand[1]) < (best[0] - _PAD_TIE_M2, best[1]):
            best = cand
    return None if best is None else _as_grasp(best[2], best[3], gripper)


def grasp_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """(distance [m] between the origins, angle [deg]) of two grasp frames (4, 4): the larger of the
    angle between their approaches and that between their closing axes (a grasp and its copy turned
    half a turn about the approach are the same grasp)."""
    approach = np.degrees(np.arccos(np.clip(T_a[:3, 2] @ T_b[:3, 2], -1.0, 1.0)))
    closing = np.degrees(np.arccos(np.clip(abs(T_a[:3, 0] @ T_b[:3, 0]), 0.0, 1.0)))
    return float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3])), float(max(approach, closing))


def lifts_back(grasp: Grasp, obj: SceneObject, K: np.ndarray, T_world_from_cam: np.ndarray, gripper: Gripper,
               tol_m: float = 0.005, tol_deg: float = 5.0) -> bool:
    """Whether the grasp's 5 keypoints in this view, rounded to whole pixels as an answer writes them,
    lift back (`lift_grasp_on_object`) to within tol_m [m] and tol_deg [deg] of it (`grasp_error`). A
    closing axis seen nearly end-on, or a flat face that lets the fingers slide along the view ray, leaves
    the points open to other grasps."""
    T_cam_from_grasp = invert_T(T_world_from_cam) @ grasp.T_world_from_grasp
    uv = np.rint(project(transform_points(T_cam_from_grasp, keypoints_grasp(grasp.width_m, gripper)), K))
    back = lift_grasp_on_object(uv, K, T_world_from_cam, gripper, obj)
    if back is None:
        return False
    d_m, a_deg = grasp_error(back.T_world_from_grasp, grasp.T_world_from_grasp)
    return d_m <= tol_m and a_deg <= tol_deg
