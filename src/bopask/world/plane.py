"""The support plane of a depth cloud → SPEC's world frame (`T_world_from_cam`), as BOP-Ask estimates it.

Pipeline: valid, non-flying depth points (object pixels kept aside when masks exist) → sequential RANSAC
of the large planes → each plane split into connected regions on a 2 cm grid → each region scored as the
support: the objects resting on it (mask instances, or without masks depth segments standing on it, with
what stands on a tray counted for the table under the tray), then the points standing on it and nothing
seen through it; without masks a higher parallel plane holding objects beats a lower one (a desk over a
cluttered floor) unless the lower holds more than twice as many → the winner refined by inverse-variance
weighted least squares on its full-resolution inliers (border cells dropped) → Rodrigues rotation of its
normal onto z, PCA yaw, origin at the inliers' median height.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from bopask.errors import FrameSkipped
from bopask.geometry import backproject
from bopask.perception.cloud import estimate_normals, flying_pixels, valid_depth
from bopask.perception.segments import DepthGrid, depth_grid, segment_percentiles, segments
from bopask.world.fit import Plane, fit_plane_lsq, plane_basis, sequential_planes
from bopask.world.frame import signed_towards_camera, world_from_plane


@dataclass(frozen=True)
class PlaneConfig:
    """Parameters of the support-plane search (lengths in metres)."""

    max_depth_m: float = 6.0  # farther returns are ignored
    max_points: int = 40000  # random subset used to find and score candidate planes
    ransac_threshold_m: float = 0.01  # at 1 m range, growing linearly with range beyond
    max_planes: int = 8
    min_plane_fraction: float = 0.005  # of the fitted points
    min_area_m2: float = 0.03  # a candidate region smaller than this is an object face, not a support
    large_plane_share: float = 0.25  # of the largest region's inliers, for a region to count all it holds
    grid_m: float = 0.02  # cell of the 2-D occupancy grid on a plane
    close_cells: int = 3  # closing radius [cells] that bridges holes objects occlude in the table
    support_height_m: float = 0.4  # points up to this high above a plane may stand on it
    min_above_m: float = 0.01  # lower than this is the plane itself (noise)
    seen_through_m: float = 0.03  # points this far below a region would be hidden by it if it were real
    normal_agreement: float = 0.866  # cos 30°: an inlier's own normal must be this close to the plane's
    rest_tolerance_m: float = 0.03  # an object rests on a plane when its lowest points are this close
    min_object_height_m: float = 0.02  # a depth segment lower than this is plane noise, not an object
    segment_threshold_m: float = 0.012  # off-plane distance (at 1 m, growing with range) of object pixels
    min_segment_px: int = 12  # samples of the depth grid an unknown object must cover
    max_object_m: float = 0.6  # a segment wider than this (diagonal) is furniture or a wall, not an object
    min_camera_height_m: float = 0.05
    max_camera_height_m: float = 4.0
    refine_iters: int = 4
    refine_points: int = 150000  # random subset of the full-resolution points used for the final fit
    min_refine_threshold_m: float = 0.003  # inlier band floor at unit noise scale (range² + 0.25 m²)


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


def _regions(plane: Plane, points: np.ndarray, normals: np.ndarray, cfg: PlaneConfig) -> list[_Candidate]:
    """The plane's inliers whose own normals agree with it, split into connected regions (holes closed)
    of at least min_area_m2. (Another surface crossing the plane leaves a strip of inliers that disagree.)
    """
    n, d = signed_towards_camera(plane.normal, plane.d)
    basis = plane_basis(n)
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


def _under(c: _Candidate, points: np.ndarray, cfg: PlaneConfig) -> np.ndarray:
    """(N,) bool: points (N, 3) below candidate c by more than seen_through_m and within its region grown
    by close_cells (its border is ragged where its inliers are sparse)."""
    grown = _Candidate(c.n, c.d, ndimage.binary_dilation(c.region, iterations=cfg.close_cells), c.origin,
                       c.basis, c.inliers, c.sigma_m)
    return (points @ c.n + c.d < -cfg.seen_through_m) & grown.cells(points, cfg.grid_m)[1]


def _parallel_above(o: _Candidate, c: _Candidate, cfg: PlaneConfig) -> bool:
    """Whether candidate o is parallel to c (within ~8°) and higher than it (nearer the camera's side)."""
    return bool(o.n @ c.n > 0.99 and o.d < c.d - cfg.seen_through_m)


def _on_surface(c: _Candidate, P: np.ndarray, ok: np.ndarray, cfg: PlaneConfig) -> np.ndarray:
    """(N,) bool: usable samples P (N, 3) [m] on candidate c's plane (3 σ) and over its region."""
    on = ok & (np.abs(P @ c.n + c.d) < 3.0 * max(c.sigma_m, 0.002))
    on[on] = c.cells(P[on], cfg.grid_m)[1]
    return on


def _resting_segments(c: _Candidate, grid: DepthGrid, cfg: PlaneConfig, others: list[_Candidate]
                      ) -> tuple[int, list[int], list[int]]:
    """Objects resting on a candidate, from the depth segments above it, which of the others they carry, and
    which of the others they hold together (most of its surface on their tops: a plane fitted across object
    tops, a lid's).

    A segment rests on it when its lowest point is on the plane, over its region, and it stands up from it
    by min_object_height_m, is lower than support_height_m and narrower than max_object_m. One that holds
    most of a higher parallel candidate's surface carries it (a tray, a box lid); one that lies under a
    higher parallel candidate (more than support_height_m up) without holding it is not an object (a table
    leg on the floor). Objects are counted as connected footprints on the plane (a segment cut in pieces by
    depth jumps is one object).
    """
    P = grid.points_cam.reshape(-1, 3)
    ok = grid.usable.ravel()
    h = np.where(ok, P @ c.n + c.d, np.nan)
    # Off the plane beyond its own noise (4 σ of its inliers) to be part of something standing on it.
    thr = np.maximum(cfg.segment_threshold_m * np.maximum(1.0, np.linalg.norm(P, axis=1)), 4.0 * c.sigma_m)
    ids, k = segments((ok & (h > thr)).reshape(grid.usable.shape), cfg.min_segment_px)
    if k == 0:
        return 0, [], []
    ids = ids.ravel()
    sel = ids > 0
    size = np.bincount(ids[sel], None, k + 1)[1:]
    inside = c.cells(P[sel], cfg.grid_m)[1]
    lo = segment_percentiles(h - thr, ids, k, 2)  # above the threshold that cut the segment off the plane
    top = segment_percentiles(h, ids, k, 98)
    uv = P @ c.basis.T
    ext = np.hypot(*(segment_percentiles(uv[:, a], ids, k, 98) - segment_percentiles(uv[:, a], ids, k, 2)
                     for a in range(2)))
    rest = ((np.bincount(ids[sel], inside.astype(float), k + 1)[1:] >= 0.5 * size) & (lo < cfg.rest_tolerance_m)
            & (top - lo > max(cfg.min_object_height_m, 4.0 * c.sigma_m)) & (top < cfg.support_height_m)
            & (ext < cfg.max_object_m))
    # Standing on it, however wide (touching objects merge into one segment): whose tops a plane may hold.
    stands = (lo < cfg.rest_tolerance_m) & (top < cfg.support_height_m)
    carried, held = [], []
    for j, o in enumerate(others):
        if not _parallel_above(o, c, cfg):
            continue
        on = _on_surface(o, P, ok, cfg)
        holds = np.bincount(ids[on], None, k + 1)[1:] >= max(5.0, 0.5 * on.sum())
        if np.any(holds & rest):
            carried.append(j)
        if on.any() and np.mean(stands[ids[on] - 1] & (ids[on] > 0)) >= 0.5:
            held.append(j)
        if c.d - o.d > cfg.support_height_m:  # a closer board above is a shelf: what stands under it counts
            under = np.bincount(ids[sel], _under(o, P[sel], cfg).astype(float), k + 1)[1:]
            rest &= holds | (under < 0.5 * size)
    # Footprints of the resting segments on the plane's grid, merged when they touch.
    m = rest[ids[sel] - 1]
    ij = np.floor((uv[sel][m] - c.origin) / cfg.grid_m).astype(np.int64)
    if len(ij) == 0:
        return 0, carried, held
    ij -= ij.min(0)
    occ = np.zeros(ij.max(0) + 1, bool)
    occ[ij[:, 0], ij[:, 1]] = True
    return int(ndimage.label(ndimage.binary_dilation(occ))[1]), carried, held


def _score(c: _Candidate, points: np.ndarray, object_ids: np.ndarray | None, cfg: PlaneConfig,
           resting: float = 0.0) -> None:
    """Support of a candidate: points standing on it over its area; objects resting on it, from the masks
    (object_ids) or else as counted on the depth segments (`resting`)."""
    h = points @ c.n + c.d
    _, inside = c.cells(points, cfg.grid_m)
    # Above the plane's own noise (4 σ of its inliers; far planes are noisier) to count as standing on it.
    above = inside & (h > max(cfg.min_above_m, 4.0 * c.sigma_m)) & (h < cfg.support_height_m)
    # A point below is seen through the plane when its line of sight crosses the plane's region.
    low = h < -cfg.seen_through_m
    hit = points[low] * (-c.d / (points[low] @ c.n))[:, None]
    below = np.zeros(len(points), bool)
    below[np.flatnonzero(low)[c.cells(hit, cfg.grid_m)[1]]] = True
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
                         rng: np.random.Generator, cfg: PlaneConfig, block_px: int,
                         depth_image: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[_Candidate, int]:
    """The best-scoring candidate region among the large planes of a cloud, and how many were scored.

    depth_image (depth_m (H, W) [m], K (3, 3)) of the cloud, when it is one view without object ids: its
    depth segments above each plane stand in for the objects.
    """
    sub = _sample(len(points_cam), cfg.max_points, rng)
    P, UV = points_cam[sub], uv_px[sub]
    O = None if object_ids is None else object_ids[sub]
    fit = np.flatnonzero(O == 0) if O is not None else np.arange(len(P))
    rng_m = np.linalg.norm(P[fit], axis=1)
    thr = cfg.ransac_threshold_m * np.maximum(1.0, rng_m)
    min_pts = max(50, int(cfg.min_plane_fraction * len(fit)))
    planes = sequential_planes(P[fit], UV[fit], thr, rng, cfg.max_planes, min_pts, block_px)
    normals = estimate_normals(P, k=16)
    grid = depth_grid(*depth_image) if O is None and depth_image is not None else None
    cands = []
    for pl in planes:
        pl = Plane(pl.normal, pl.d, fit[pl.inliers])
        cands += [c for c in _regions(pl, P, normals, cfg)
                  if cfg.min_camera_height_m <= c.d <= cfg.max_camera_height_m]
    resting = [0] * len(cands)
    if grid is not None:
        # Objects on a tray count for the table the tray rests on: the support is under the most objects.
        seg = [_resting_segments(c, grid, cfg, cands) for c in cands]
        carried = {(i, j) for i in range(len(cands)) for j in seg[i][1]}
        held = {(i, j) for i in range(len(cands)) for j in seg[i][2]}
        resting = [seg[i][0] + sum(seg[j][0] for j in range(len(cands)) if (i, j) in carried)
                   for i in range(len(cands))]
    # A support is one of the view's large planes: a region with under a quarter of the largest's inliers
    # (a face, or a tilted fit across object tops) counts the objects it seems to hold in proportion.
    most = max((c.inliers for c in cands), default=1)
    for c, r in zip(cands, resting, strict=True):
        share = c.inliers / (cfg.large_plane_share * most)
        _score(c, P, O, cfg, round(r * share, 2) if grid is not None and share < 1.0 else r)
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
    ib = int(np.argmax([c.score for c in cands]))
    best = cands[ib]
    if grid is not None:
        # Unknown objects on the floor around a desk: a higher parallel plane with objects that does not
        # rest on the winner wins unless the winner holds more than twice as many; not one whose surface is
        # mostly the tops of objects standing on the winner.
        higher = [c for j, c in enumerate(cands) if _parallel_above(c, best, cfg) and resting[j] >= 1
                  and resting[ib] <= 2 * resting[j] and (ib, j) not in carried | held]
        if higher:
            best = max(higher, key=lambda c: c.score)
            best.info["over_lower_plane"] = True
    return best, len(cands)


def _noise_scale(points_cam: np.ndarray) -> np.ndarray:
    """(N,) relative depth-noise σ of points (N, 3) [m]: RGB-D noise grows as a·z² + b (b/a ≈ 0.25 m²)."""
    return np.einsum("ij,ij->i", points_cam, points_cam) + 0.25


def refine_support(c: _Candidate, points_cam: np.ndarray, cfg: PlaneConfig
                   ) -> tuple[np.ndarray, float, np.ndarray, float]:
    """Weighted least squares of the support candidate on points_cam (N, 3) [m] (full resolution, objects
    left out): the points over its region shrunk by one cell (its border holds the table's edge face and
    mixed returns), inverse-variance weights, inliers within 2.5 robust σ of the noise model.

    Returns (n (3,), d, inlier points (M, 3), tolerance [m] at unit noise scale).
    """
    shrunk = _Candidate(c.n, c.d, ndimage.binary_erosion(c.region), c.origin, c.basis, c.inliers, c.sigma_m)
    inside = shrunk.cells(points_cam, cfg.grid_m)[1]
    if inside.sum() < 0.5 * c.cells(points_cam, cfg.grid_m)[1].sum():  # a thin region: keep its border
        inside = c.cells(points_cam, cfg.grid_m)[1]
    fit = points_cam[inside]
    scale = _noise_scale(fit)
    w = 1.0 / scale**2
    n, d = c.n, c.d
    inl = np.abs(fit @ n + d) < cfg.ransac_threshold_m * np.maximum(1.0, np.sqrt(scale))
    tol = cfg.ransac_threshold_m
    for _ in range(cfg.refine_iters):
        if inl.sum() < 3:
            break
        n, d = signed_towards_camera(*fit_plane_lsq(fit[inl], w[inl]))
        e = (fit @ n + d) / scale
        tol = max(cfg.min_refine_threshold_m, 2.5 * 1.4826 * float(np.median(np.abs(e[inl]))))
        inl = np.abs(e) < tol
    if inl.sum() < 3:
        raise FrameSkipped("support plane lost its inliers in refinement")
    return n, float(d), fit[inl], tol


def world_from_cloud(points_cam: np.ndarray, uv_px: np.ndarray, object_ids: np.ndarray | None = None,
                     seed: int = 0, cfg: PlaneConfig | None = None, block_px: int = 48,
                     depth_image: tuple[np.ndarray, np.ndarray] | None = None) -> WorldEstimate:
    """World frame from a cloud (N, 3) [m] in the (reference) camera frame.

    uv_px (N, 2) int: pixel of each point (for image-local RANSAC triplets; offset per view when fused).
    object_ids (N,) int: instance id of each point, 0 = not an object; None when no masks exist.
    depth_image: (depth_m (H, W) [m], K (3, 3)) when the cloud is that one view (see choose_support_plane).
    Raises FrameSkipped when no plane qualifies as a support.
    """
    cfg = cfg or PlaneConfig()
    rng = np.random.default_rng(seed)
    if len(points_cam) < 100:
        raise FrameSkipped(f"only {len(points_cam)} valid depth points")
    best, n_cands = choose_support_plane(points_cam, uv_px, object_ids, rng, cfg, block_px, depth_image)
    full = points_cam if object_ids is None else points_cam[object_ids == 0]
    n, d, inl_pts, tol_m = refine_support(best, full[_sample(len(full), cfg.refine_points, rng)], cfg)
    T, height = world_from_plane(n, inl_pts)
    resid = float(np.sqrt(np.mean((inl_pts @ n + d) ** 2)))
    # Inliers counted on every point, not only the refinement subset.
    near = np.abs(full @ n + d) < tol_m * _noise_scale(full)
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
    keep = None if exclude_mask is None else np.where(exclude_mask.astype(bool), 0, depth_m)
    return world_from_cloud(pts, uv, ids, seed, cfg, block, (depth_m if keep is None else keep, K))
