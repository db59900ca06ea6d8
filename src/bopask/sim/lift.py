"""A trajectory answer's 2D points lifted to a world path (grasp answers: `bopask.grasp.lift`).

A point's height cannot be seen, so the path's ends are put over the objects it joins (the point of each
end's ray nearest the vertical through that object's centre), and the points between at heights
interpolated along the image path; without the objects, every point meets the horizontal plane
`height_m` above the table.
"""

from __future__ import annotations

import numpy as np

from bopask.geometry import pixel_rays, transform_directions


def _rays_world(points_px: np.ndarray, K: np.ndarray, T_world_from_cam: np.ndarray) -> np.ndarray:
    return transform_directions(T_world_from_cam, pixel_rays(K, points_px))


def ray_height_over(origin: np.ndarray, ray: np.ndarray, xy: np.ndarray) -> float:
    """World height [m] of the point of the ray origin + t·ray (3,), t > 0, nearest (in xy) the
    vertical line through xy (2,)."""
    d = ray[:2]
    t = max(float((xy - origin[:2]) @ d / max(float(d @ d), 1e-12)), 0.0)
    return float(origin[2] + t * ray[2])


def answer_heights(points_px: np.ndarray, heights_m: np.ndarray, ref_path_2d: np.ndarray) -> np.ndarray:
    """Heights (M,) [m] for the M points_px (M, 2) of an answer: the planner's heights_m (N,) at the
    points of its path ref_path_2d (N, 2) [px], carried over by share of image arc length (the answer's
    k-th of M points takes the height at the same share along the planner's path)."""
    def share(p: np.ndarray) -> np.ndarray:
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        return arc / arc[-1] if arc[-1] > 0 else np.linspace(0.0, 1.0, len(p))
    return np.interp(share(points_px), share(ref_path_2d), heights_m)


def lift_path(points_px: np.ndarray, K: np.ndarray, T_world_from_cam: np.ndarray, height_m: float = 0.20,
              ends_xy: np.ndarray | None = None, heights_m: np.ndarray | None = None,
              ref_path_2d: np.ndarray | None = None) -> np.ndarray | None:
    """World path (N, 3) [m] of points_px (N, 2). With heights_m (R,) [m], the heights the planner used at
    the points of its path ref_path_2d (R, 2) [px] (a record's `heights_m` and `path_2d`), each ray meets
    its height (`answer_heights`), so the ends come over the objects the planner ended over; with ends_xy
    too, each end is instead the point of its ray nearest its object's centre at that height (a ray that
    meets its height at a grazing angle, from a camera about as high, would move the end by far more than
    a pixel's worth along the table); else, with
    ends_xy (2, 2) [m] (centres of the object to move and of its goal), the ends' heights are where their
    rays pass over those centres and the points between are interpolated by image arc length; without
    either, every ray meets the plane z = height_m. None when fewer than 2 points or a ray misses its
    height (parallel, or behind the camera)."""
    pts = np.asarray(points_px, float)
    if pts.ndim != 2 or len(pts) < 2 or not np.all(np.isfinite(pts)):
        return None
    origin = T_world_from_cam[:3, 3]
    d = _rays_world(pts, K, T_world_from_cam)
    if heights_m is not None and ref_path_2d is not None:
        heights = answer_heights(pts, np.asarray(heights_m, float), np.asarray(ref_path_2d, float))
    elif ends_xy is None:
        heights = np.full(len(pts), height_m)
    else:
        h0, h1 = (ray_height_over(origin, d[k], np.asarray(ends_xy[j], float)) for j, k in ((0, 0), (1, -1)))
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        heights = h0 + (h1 - h0) * arc / arc[-1] if arc[-1] > 0 else np.full(len(pts), h0)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (heights - origin[2]) / d[:, 2]
    if heights_m is not None and ref_path_2d is not None and ends_xy is not None:
        for j, k in ((0, 0), (1, len(pts) - 1)):
            target = np.array([*np.asarray(ends_xy[j], float), heights[k]])
            t[k] = float((target - origin) @ d[k]) / float(d[k] @ d[k])
    if not np.all(np.isfinite(t) & (t > 0)):
        return None
    return origin + t[:, None] * d
