"""The support plane of a depth cloud → SPEC's world frame (`T_world_from_cam`), as BOP-Ask estimates it.

Pipeline: valid, non-flying depth points (object pixels kept aside when masks exist) → sequential RANSAC
of the large planes → each plane split into connected regions on a 2 cm grid → each region scored as the
support: the points standing on it (up to 0.4 m above it, over its area; with masks, the objects resting
on it) and nothing seen through it → the winner refined by weighted least squares on its full-resolution
inliers → Rodrigues rotation of its normal onto z, PCA yaw, origin at the inliers' median height.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from bopask.errors import FrameSkipped
from bopask.geometry import backproject
from bopask.perception.cloud import estimate_normals, flying_pixels, valid_depth
from bopask.world.fit import Plane, fit_plane_lsq, sequential_planes
from bopask.world.frame import signed_towards_camera, world_from_plane


@dataclass(frozen=True)
class PlaneConfig:
    """Parameters of the support-plane search (lengths in metres)."""

    max_depth_m: float = 6.0  # farther returns are ignored
    max_points: int = 40000  # random subset used to find and score candidate planes
    ransac_threshold_m: float = 0.01  # at 1 m range, growing linearly with range beyond
    max_planes: int = 6
    min_plane_fraction: float = 0.02  # of the fitted points
    min_area_m2: float = 0.03  # a candidate region smaller than this is an object face, not a support
    grid_m: float = 0.02  # cell of the 2-D occupancy grid on a plane
    close_cells: int = 3  # closing radius [cells] that bridges holes objects occlude in the table
    support_height_m: float = 0.4  # points up to this high above a plane may stand on it
    min_above_m: float = 0.01  # lower than this is the plane itself (noise)
    seen_through_m: float = 0.03
    normal_agreement: float = 0.866  # cos 30°: an inlier's own normal must be this close to the plane's  # points this far below a region would be hidden by it if it were real
    rest_tolerance_m: float = 0.03  # an object rests on a plane when its lowest points are this close
    min_camera_height_m: float = 0.05
    max_camera_height_m: float = 4.0
    refine_iters: int = 4
    refine_points: int = 150000  # random subset of the full-resolution points used for the final fit
    min_refine_threshold_m: float = 0.003


@dataclass
class WorldEstimate:
    """An estimated world frame for one camera (or one layout's reference camera)."""

    T_world_from_cam: np.ndarray  # (4, 4) [m]
    table_normal_cam: np.ndarray  # (3,) unit, pointing to the camera's side
    camera_height_m: float
    inliers: int
    residual_m: float  # RMS distance of the inliers to the plane
    source: str  # "depth" | "models" | "given"
    extras: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        """SPEC's keys (T_world_from_cam, table_normal_cam, camera_height_m, inliers) plus extras."""
        return {"T_world_from_cam": np.asarray(self.T_world_from_cam).tolist(),
                "table_normal_cam": [float(x) for x in self.table_normal_cam],
                "camera_height_m": float(self.camera_height_m), "inliers": int(self.inliers),
                "residual_m": float(self.residual_m), "source": self.source} | self.extras


@dataclass
class _Candidate:
    n: np.ndarray
    d: float
    region: np.ndarray  # (gh, gw) bool occupancy on the plane grid
    origin: np.ndarray  # (2,) plane coordinates of cell (0, 0)
    basis: np.ndarray  # (2, 3) in-plane axes
    inliers: int
    sigma_m: float  # robust σ of the inliers' distances to the plane
    score: float = 0.0
    info: dict = field(default_factory=dict)

    def cells(self, points: np.ndarray, grid_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Grid cell (N, 2) int of points (N, 3) projected on the plane, and whether it is in the region."""
        ij = np.floor((points @ self.basis.T - self.origin) / grid_m).astype(np.int64)
        gh, gw = self.region.shape
        ok = (ij[:, 0] >= 0) & (ij[:, 0] < gh) & (ij[:, 1] >= 0) & (ij[:, 1] < gw)
        inside = np.zeros(len(points), bool)
        inside[ok] = self.region[ij[ok, 0], ij[ok, 1]]
        return ij, inside


def _plane_basis(n: np.ndarray) -> np.ndarray:
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(n, a)
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(n, u)])


def _regions(plane: Plane, points: np.ndarray, normals: np.ndarray, cfg: PlaneConfig) -> list[_Candidate]:
    """The plane's inliers whose own normals agree with it, split into connected regions (holes closed)
    of at least min_area_m2. (Another surface crossing the plane leaves a strip of inliers that disagree.)
    """
    n, d = signed_towards_camera(plane.normal, plane.d)
    basis = _plane_basis(n)
    inl = plane.inliers[np.abs(normals[plane.inliers] @ n) > cfg.normal_agreement]
    if len(inl) == 0:
        return []
    uv = points[inl] @ basis.T
    origin = uv.min(0) - (cfg.close_cells + 1) * cfg.grid_m
    ij = np.floor((uv - origin) / cfg.grid_m).astype(np.int64)
    shape = ij.max(0) + cfg.close_cells + 2
    occ = np.zeros(shape, bool)
    occ[ij[:, 0], ij[:, 1]] = True
    st = ndimage.generate_binary_structure(2, 2)
    closed = ndimage.binary_fill_holes(ndimage.binary_closing(occ, st, iterations=cfg.close_cells))
    lab, k = ndimage.label(closed, st)
    out = []
    comp = lab[ij[:, 0], ij[:, 1]]
    r = np.abs(points[inl] @ n + d)
    for c in range(1, k + 1):
        region = lab == c
        if region.sum() * cfg.grid_m**2 >= cfg.min_area_m2:
            rc = r[comp == c]
            out.append(_Candidate(n, d, region, origin, basis, len(rc), 1.4826 * float(np.median(rc))))
    return out


def _score(c: _Candidate, points: np.ndarray, object_ids: np.ndarray | None, cfg: PlaneConfig) -> None:
    """Support of a candidate: points standing on it over its area; with masks, objects resting on it."""
    h = points @ c.n + c.d
    _, inside = c.cells(points, cfg.grid_m)
    # Above the plane's own noise (4 σ of its inliers; far planes are noisier) to count as standing on it.
    above = inside & (h > max(cfg.min_above_m, 4.0 * c.sigma_m)) & (h < cfg.support_height_m)
    # A point below is seen through the plane when its line of sight crosses the plane's region.
    low = h < -cfg.seen_through_m
    hit = points[low] * (-c.d / (points[low] @ c.n))[:, None]
    below = np.zeros(len(points), bool)
    below[np.flatnonzero(low)[c.cells(hit, cfg.grid_m)[1]]] = True
    resting = 0
    if object_ids is not None and np.any(object_ids > 0):
        obj = object_ids > 0
        above = inside & obj & (h > -cfg.rest_tolerance_m) & (h < cfg.support_height_m)
        below &= ~obj
        for oid in np.unique(object_ids[above]):
            hi = h[(object_ids == oid) & inside]
            if len(hi) >= 10 and abs(np.percentile(hi, 2)) < cfg.rest_tolerance_m:
                resting += 1
    # Soft prior of an upright camera: a support rarely faces the image's side or bottom.
    prior = 1.0 - 0.5 * max(0.0, abs(c.n[0]) - 0.5) - 0.5 * max(0.0, c.n[1] + 0.2)
    support = float(above.sum()) - float(below.sum())
    c.score = prior * (1e6 * resting + max(support, 0.0) + 0.01 * c.inliers)
    c.info = {"support_points": int(above.sum()), "seen_through": int(below.sum()), "resting_objects": resting}


def _centre_depth(c: _Candidate, grid_m: float) -> float:
    """Depth [m] at which the optical axis meets the candidate's region (inf if it misses)."""
    if c.n[2] >= -1e-6:
        return np.inf
    z = -c.d / c.n[2]
    return z if c.cells(np.array([[0.0, 0.0, z]]), grid_m)[1][0] else np.inf


def _sample(n: int, k: int, rng: np.random.Generator) -> np.ndarray:
    return np.arange(n) if n <= k else np.sort(rng.choice(n, k, replace=False))


def choose_support_plane(points_cam: np.ndarray, uv_px: np.ndarray, object_ids: np.ndarray | None,
                         rng: np.random.Generator, cfg: PlaneConfig, block_px: int) -> tuple[_Candidate, int]:
    """The best-scoring candidate region among the large planes of a cloud, and how many were scored."""
    sub = _sample(len(points_cam), cfg.max_points, rng)
    P, UV = points_cam[sub], uv_px[sub]
    O = None if object_ids is None else object_ids[sub]
    fit = np.flatnonzero(O == 0) if O is not None else np.arange(len(P))
    rng_m = np.linalg.norm(P[fit], axis=1)
    thr = cfg.ransac_threshold_m * np.maximum(1.0, rng_m)
    min_pts = max(50, int(cfg.min_plane_fraction * len(fit)))
    planes = sequential_planes(P[fit], UV[fit], thr, rng, cfg.max_planes, min_pts, block_px)
    normals = estimate_normals(P, k=16)
    cands = []
    for pl in planes:
        pl = Plane(pl.normal, pl.d, fit[pl.inliers])
        for c in _regions(pl, P, normals, cfg):
            if cfg.min_camera_height_m <= c.d <= cfg.max_camera_height_m:
                _score(c, P, O, cfg)
                cands.append(c)
    # Tie-break for bare scenes: the table is the nearest large plane under the image centre.
    depths = [_centre_depth(c, cfg.grid_m) for c in cands]
    if cands and np.isfinite(min(depths)):
        nearest = cands[int(np.argmin(depths))]
        nearest.score += 0.02 * len(P)
        nearest.info["under_centre"] = True
    if not cands:
        raise FrameSkipped(f"no support plane: {len(planes)} planes found, none of at least "
                           f"{cfg.min_area_m2} m² between {cfg.min_camera_height_m} and "
                           f"{cfg.max_camera_height_m} m below the camera")
    return max(cands, key=lambda c: c.score), len(cands)


def world_from_cloud(points_cam: np.ndarray, uv_px: np.ndarray, object_ids: np.ndarray | None = None,
                     seed: int = 0, cfg: PlaneConfig | None = None, block_px: int = 48) -> WorldEstimate:
    """World frame from a cloud (N, 3) [m] in the (reference) camera frame.

    uv_px (N, 2) int: pixel of each point (for image-local RANSAC triplets; offset per view when fused).
    object_ids (N,) int: instance id of each point, 0 = not an object; None when no masks exist.
    Raises FrameSkipped when no plane qualifies as a support.
    """
    cfg = cfg or PlaneConfig()
    rng = np.random.default_rng(seed)
    if len(points_cam) < 100:
        raise FrameSkipped(f"only {len(points_cam)} valid depth points")
    best, n_cands = choose_support_plane(points_cam, uv_px, object_ids, rng, cfg, block_px)
    full = points_cam if object_ids is None else points_cam[object_ids == 0]
    fit = full[_sample(len(full), cfg.refine_points, rng)]
    _, inside = best.cells(fit, cfg.grid_m)
    fit = fit[inside]
    rng_m = np.linalg.norm(fit, axis=1)
    thr = cfg.ransac_threshold_m * np.maximum(1.0, rng_m)
    n, d = best.n, best.d
    # Nearer points are more precise (depth noise grows with range): weight 1/range².
    w = 1.0 / np.maximum(rng_m, 0.1) ** 2
    inl = np.abs(fit @ n + d) < thr
    mad = cfg.ransac_threshold_m / 3.0
    for _ in range(cfg.refine_iters):
        if inl.sum() < 3:
            break
        n, d = signed_towards_camera(*fit_plane_lsq(fit[inl], w[inl]))
        r = fit @ n + d
        mad = 1.4826 * np.median(np.abs(r[inl]))
        inl = np.abs(r) < np.maximum(cfg.min_refine_threshold_m, 3.0 * mad) * np.maximum(1.0, rng_m)
    inl_pts = fit[inl]
    if len(inl_pts) < 3:
        raise FrameSkipped("support plane lost its inliers in refinement")
    T, height = world_from_plane(n, inl_pts)
    resid = float(np.sqrt(np.mean((inl_pts @ n + d) ** 2)))
    # Inliers counted on every point, not only the refinement subset.
    r_full = np.abs(full @ n + d)
    near = r_full < np.maximum(cfg.min_refine_threshold_m, 3.0 * mad) * np.maximum(1.0, np.linalg.norm(full, axis=1))
    n_inl = int(best.cells(full[near], cfg.grid_m)[1].sum())
    return WorldEstimate(T, n, height, n_inl, resid, "depth",
                         {"candidates": n_cands} | best.info)


def depth_points(depth_m: np.ndarray, K: np.ndarray, exclude_mask: np.ndarray | None = None,
                 max_depth_m: float = PlaneConfig.max_depth_m) -> tuple[np.ndarray, np.ndarray]:
    """Valid, non-flying points_cam (N, 3) [m] within max_depth_m and outside exclude_mask, and uv_px (N, 2)."""
    keep = valid_depth(depth_m) & ~flying_pixels(depth_m) & (np.nan_to_num(depth_m) <= max_depth_m)
    if exclude_mask is not None:
        keep &= ~exclude_mask.astype(bool)
    return backproject(depth_m, K, keep)


def world_from_depth(depth_m: np.ndarray, K: np.ndarray, exclude_mask: np.ndarray | None = None,
                     object_mask: np.ndarray | None = None, seed: int = 0,
                     cfg: PlaneConfig | None = None) -> WorldEstimate:
    """World frame of one depth image (H, W) [m] with intrinsics K (3, 3).

    exclude_mask (H, W) bool: pixels to ignore entirely. object_mask (H, W) bool or int instance ids
    (0 = background): object pixels, kept out of the plane fit and used to pick the plane they rest on.
    """
    cfg = cfg or PlaneConfig()
    pts, uv = depth_points(depth_m, K, exclude_mask, cfg.max_depth_m)
    ids = None
    if object_mask is not None:
        ids = np.asarray(object_mask)[uv[:, 1], uv[:, 0]].astype(np.int64)
    block = max(16, max(depth_m.shape) // 24)
    return world_from_cloud(pts, uv, ids, seed, cfg, block)
