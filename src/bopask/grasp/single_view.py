"""One capture sees one side of an object: trustworthy normals, and a completion of the hidden side.

Normals are re-estimated from the object's own points only (so the table and the background never mix
in at the silhouette) and marked unreliable at grazing view angles, at the rim of the observed patch
(depth edges, where flying pixels live) and where the neighbourhood is not a surface.
The hidden side is hypothesised from a fitted primitive: a surface of revolution about a vertical axis
when the sides fit one (cans, bottles, jars, bowls standing on the table; from the points' circle, or
from their normals when only a sliver is seen), otherwise the vertical prism over the object's
footprint (boxes, and anything else standing on its base), whose hidden walls count as supported only
where the measured footprint reaches them. Hypothesised points where the camera saw through (in front of
the nearest surface it measured along their ray) are dropped: that space is empty. The world is z-up with
the table at z = 0.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import minimum_filter
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, Delaunay, QhullError, cKDTree

from bopask.geometry import project, transform_points
from bopask.perception.cloud import VOXEL_M, noise_sigma_m, voxel_down_normals

MIN_Z_M = 0.003  # object points this close to the table are table or mask leakage
SUPPORT_M = 0.008  # a hidden wall this close in plan to a measured point is where the measurement ends
# Hidden walls stop this far below the local top: where a guessed wall meets the top face is an edge (rounded,
# eroded by the mask, the top's height smoothed), no place for a finger pad.
WALL_TOP_MARGIN_M = 0.006


@dataclass(frozen=True)
class ObjectCloud:
    """Points of one object for grasping, in the world frame [m]."""

    points: np.ndarray  # (N, 3) reliable observed points, then hypothesised hidden ones
    normals: np.ndarray  # (N, 3) unit outward normals
    observed: np.ndarray  # (N,) bool: True for measured points
    primitive: str  # "revolution" | "mirror" | "prism" | "none"
    supported: np.ndarray | None = None  # (N,) bool: measured, or hidden where the evidence fixes it (None: all)


def local_normals(points: np.ndarray, viewpoint: np.ndarray, k: int = 24, radius_m: float = 0.012,
                  max_planarity: float = 0.08, max_rim_offset: float = 0.3, min_cos_view: float = 0.25
                  ) -> tuple[np.ndarray, np.ndarray]:
    """PCA normals (N, 3) of points (N, 3) [m] facing `viewpoint` (3,), and which are reliable (N,) bool.

    Unreliable: fewer than 6 neighbours within radius_m; smallest/total covariance eigenvalue above
    max_planarity (an edge or noise); neighbour centroid off the point by more than max_rim_offset of
    the neighbourhood radius in the tangent plane (the rim of the observed surface: a silhouette or an
    occlusion edge); |n·view ray| below min_cos_view (grazing, the depth-edge case).
    """
    N = len(points)
    if N < 6:
        return np.zeros((N, 3)), np.zeros(N, bool)
    k = min(k, N)
    dist, idx = cKDTree(points).query(points, k=k)
    w = (dist <= radius_m).astype(float)
    cnt = w.sum(1)
    nb = points[idx]  # (N, k, 3)
    mean = (w[..., None] * nb).sum(1) / np.maximum(cnt, 1)[:, None]
    dev = (nb - mean[:, None]) * w[..., None]
    cov = np.einsum("nki,nkj->nij", dev, dev) / np.maximum(cnt, 1)[:, None, None]
    evals, evecs = np.linalg.eigh(cov)
    n = evecs[:, :, 0]
    ray = viewpoint - points
    ray /= np.maximum(np.linalg.norm(ray, axis=1, keepdims=True), 1e-12)
    n *= np.where(np.einsum("ij,ij->i", n, ray) < 0, -1.0, 1.0)[:, None]
    planarity = evals[:, 0] / np.maximum(evals.sum(1), 1e-18)
    off = mean - points
    off -= np.einsum("ij,ij->i", off, n)[:, None] * n
    r_eff = np.max(np.where(w > 0, dist, 0), axis=1)
    rim = np.linalg.norm(off, axis=1) > max_rim_offset * np.maximum(r_eff, 1e-9)
    grazing = np.abs(np.einsum("ij,ij->i", n, ray)) < min_cos_view
    ok = (cnt >= 6) & (planarity <= max_planarity) & ~rim & ~grazing
    return n, ok


def fit_vertical_axis(points: np.ndarray, normals: np.ndarray, bin_m: float = 0.01, max_rms_m: float = 0.003,
                      max_radius_m: float = 0.15, min_span_deg: float = 90.0) -> np.ndarray | None:
    """Centre (2,) [m] of a vertical axis of revolution through the side points, or None when they are
    not on one: a common-centre circle fit (Kåsa) with one radius per height bin of bin_m [m]."""
    side = np.abs(normals[:, 2]) < 0.7
    p = points[side]
    if len(p) < 30:
        return None
    b = np.floor(p[:, 2] / bin_m).astype(np.int64)
    _, inv = np.unique(b, return_inverse=True)
    K = int(inv.max()) + 1
    A = np.zeros((len(p), 2 + K))
    A[:, 0], A[:, 1] = 2 * p[:, 0], 2 * p[:, 1]
    A[np.arange(len(p)), 2 + inv] = 1
    sol, *_ = np.linalg.lstsq(A, (p[:, :2] ** 2).sum(1), rcond=None)
    c = sol[:2]
    r2 = sol[2:] + c @ c
    if np.any(r2 <= 0):
        return None
    r_bin = np.sqrt(r2)
    rho = np.linalg.norm(p[:, :2] - c, axis=1)
    rms = float(np.sqrt(np.mean((rho - r_bin[inv]) ** 2)))
    ang = np.sort(np.arctan2(p[:, 1] - c[1], p[:, 0] - c[0]))
    gaps = np.diff(np.concatenate([ang, ang[:1] + 2 * np.pi]))
    span = np.rad2deg(2 * np.pi - gaps.max())
    if rms > max_rms_m or r_bin.max() > max_radius_m or span < min_span_deg:
        return None
    return c


def axis_from_normals(points: np.ndarray, normals: np.ndarray, bin_m: float = 0.01, max_rms_m: float = 0.003,
                      max_radius_m: float = 0.15, min_side: int = 10) -> np.ndarray | None:
    """Centre (2,) [m] of a vertical axis of revolution from the side points' normals, or None: least
    squares of p_xy = c + r_bin · n̂_xy over points (N, 3) and unit normals (N, 3), one radius per height
    bin of bin_m [m], accepted when the points lie at their bin's radius (rms ≤ max_rms_m, 0 < r ≤
    max_radius_m). A sliver of a side fixes it (a jar seen past a neighbour), where a circle fit to the
    positions alone is ill-conditioned; a flat face's parallel normals leave its rms large."""
    side = np.abs(normals[:, 2]) < 0.7
    if side.sum() < min_side:
        return None
    p = points[side]
    n = normals[side, :2] / np.maximum(np.linalg.norm(normals[side, :2], axis=1, keepdims=True), 1e-12)
    _, inv = np.unique(np.floor(p[:, 2] / bin_m).astype(np.int64), return_inverse=True)
    K = int(inv.max()) + 1
    A = np.zeros((2 * len(p), 2 + K))
    ev = np.arange(0, 2 * len(p), 2)
    A[ev, 0], A[ev + 1, 1] = 1, 1
    A[ev, 2 + inv], A[ev + 1, 2 + inv] = n[:, 0], n[:, 1]
    sol, *_ = np.linalg.lstsq(A, p[:, :2].ravel(), rcond=None)
    c, r_bin = sol[:2], sol[2:]
    rms = float(np.sqrt(np.mean((np.linalg.norm(p[:, :2] - c, axis=1) - r_bin[inv]) ** 2)))
    if rms > max_rms_m or r_bin.min() <= 0 or r_bin.max() > max_radius_m:
        return None
    return c


def revolve(points: np.ndarray, normals: np.ndarray, centre_xy: np.ndarray, step_deg: float = 10.0
            ) -> tuple[np.ndarray, np.ndarray]:
    """Copies of points and normals (N, 3) turned about the vertical axis through centre_xy (2,) in
    step_deg steps (the full turn, excluding 0°). Returns (M, 3), (M, 3)."""
    ang = np.deg2rad(np.arange(step_deg, 360.0, step_deg))
    c, s = np.cos(ang), np.sin(ang)
    R = np.zeros((len(ang), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1
    o = np.array([centre_xy[0], centre_xy[1], 0.0])
    p = np.einsum("aij,nj->ani", R, points - o) + o
    n = np.einsum("aij,nj->ani", R, normals)
    return p.reshape(-1, 3), n.reshape(-1, 3)


def outer_normals(points: np.ndarray, normals: np.ndarray, centre_xy: np.ndarray) -> np.ndarray:
    """Unit normals (N, 3) of points (N, 3) [m] on a surface of revolution about the vertical axis through
    centre_xy (2,), their radial part turned outward where it faces the axis: a cup or bowl seen from above
    shows the inside of its far wall, and its hidden side, what a finger closing from outside meets, is the
    outside of that thin wall."""
    r = points[:, :2] - centre_xy
    r /= np.maximum(np.linalg.norm(r, axis=1, keepdims=True), 1e-12)
    radial = np.einsum("ij,ij->i", normals[:, :2], r)
    out = normals.copy()
    out[:, :2] -= 2 * np.minimum(radial, 0)[:, None] * r
    return out


# Measured points closer than this in plan are one surface (6 mm voxels' centroids lie up to two voxels apart);
# the triangles of a wider gap are where a concavity may be.
BRIDGE_M = 2 * VOXEL_M
# A concavity this shallow (from the convex hull) keeps the hull's wall: a finger closing on it meets the object
# at most this much further in.
POCKET_M = SUPPORT_M
# A concavity is air, not unmeasured object (an occluded or missing part, the unseen back), when the camera saw
# through this share of it, at half the height of the object beside it.
POCKET_SEEN_EMPTY = 0.5
OUTLINE_SMOOTH_M = 0.01  # a concavity's outline (through its outermost points) has its normals averaged over this


def footprint_edges(points: np.ndarray, seen_empty_fn: Callable[[np.ndarray], np.ndarray] | None = None,
                    near_m: float = 0.015) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The outline of an object's footprint from its points (N, 3) [m, world]: segment starts (E, 2), ends
    (E, 2) and unit outward normals (E, 2) in plan.

    The convex hull of the points in plan, except over the concavities the camera saw through: the
    Delaunay triangles of the points with a side longer than BRIDGE_M, connected to each other and to the
    hull, deeper than POCKET_M from it, with POCKET_SEEN_EMPTY of their centroids seen empty by
    `seen_empty_fn` (world points (M, 3) → (M,) bool) at half the height of the highest point within near_m
    [m]. There the outline follows the concavity's outermost points (a T, an L, a banana's inner side), its
    normals averaged over OUTLINE_SMOOTH_M; without seen_empty_fn it is the hull."""
    empty = np.zeros((0, 2))
    xy = points[:, :2]
    try:
        hull = ConvexHull(xy)
    except QhullError:  # collinear or too few points
        return empty, empty, empty
    ring = xy[hull.vertices]  # counter-clockwise
    seg = np.roll(ring, -1, axis=0) - ring
    hull_edges = ring, np.roll(ring, -1, axis=0), np.stack([seg[:, 1], -seg[:, 0]], 1) / np.linalg.norm(
        seg, axis=1)[:, None]  # right of a ccw edge
    if seen_empty_fn is None:
        return hull_edges
    tri = Delaunay(xy)
    simp, nbr = tri.simplices, tri.neighbors
    corner = xy[simp]  # (T, 3, 2)
    dropped = np.linalg.norm(corner - np.roll(corner, -1, axis=1), axis=2).max(1) > BRIDGE_M
    d_idx = np.flatnonzero(dropped)
    pos = np.full(len(simp), -1)
    pos[d_idx] = np.arange(len(d_idx))
    nb = nbr[d_idx]
    link = (nb >= 0) & dropped[np.maximum(nb, 0)]
    rows = np.repeat(np.arange(len(d_idx)), 3)[link.ravel()]
    n_comp, comp = connected_components(coo_matrix((np.ones(len(rows)), (rows, pos[nb[link]])),
                                                   shape=(len(d_idx),) * 2), directed=False)
    # How far inside the hull a point lies: its distance to the nearest hull edge (n·x + d ≤ 0 inside).
    depth = -(xy @ hull.equations[:, :2].T + hull.equations[:, 2]).max(1)
    on_hull = np.zeros(n_comp, bool)
    np.logical_or.at(on_hull, comp, (nb < 0).any(1))
    deepest = np.zeros(n_comp)
    np.maximum.at(deepest, comp, depth[simp[d_idx]].max(1))
    cand = np.flatnonzero((on_hull & (deepest > POCKET_M))[comp])  # into d_idx
    if len(cand) == 0:
        return hull_edges
    centre = corner[d_idx[cand]].mean(1)
    hits = cKDTree(xy).query_ball_point(centre, near_m)
    half = np.array([points[h, 2].max() / 2 if h else points[:, 2].max() / 2 for h in hits])
    seen = np.zeros(n_comp)
    np.add.at(seen, comp[cand], seen_empty_fn(np.column_stack([centre, half])))
    open_comp = seen >= POCKET_SEEN_EMPTY * np.maximum(np.bincount(comp[cand], minlength=n_comp), 1)
    open_comp &= on_hull & (deepest > POCKET_M)
    if not open_comp.any():
        return hull_edges
    inside = np.ones(len(simp), bool)
    inside[d_idx[open_comp[comp]]] = False
    t, k = np.nonzero(inside[:, None] & ((nbr < 0) | ~inside[np.maximum(nbr, 0)]))
    a, b, opp = xy[simp[t, (k + 1) % 3]], xy[simp[t, (k + 2) % 3]], xy[simp[t, k]]
    seg = b - a
    out_n = np.stack([seg[:, 1], -seg[:, 0]], 1) / np.maximum(np.linalg.norm(seg, axis=1), 1e-12)[:, None]
    out_n *= np.where(np.einsum("ij,ij->i", out_n, opp - a) > 0, -1.0, 1.0)[:, None]
    # The hull's edges are straight; the outline through a concavity's outermost points zigzags: each of its
    # edges takes the length-weighted mean normal of those near it (the normal of their chord).
    pocket = nbr[t, k] >= 0
    mid, w = (a + b)[pocket] / 2, np.linalg.norm(seg[pocket], axis=1)
    near = cKDTree(mid).sparse_distance_matrix(cKDTree(mid), OUTLINE_SMOOTH_M, output_type="coo_matrix")
    avg = coo_matrix((w[near.col], (near.row, near.col)), shape=(len(mid),) * 2) @ out_n[pocket]
    avg += w[:, None] * out_n[pocket]  # the distance matrix leaves out each edge itself
    out_n[pocket] = avg / np.maximum(np.linalg.norm(avg, axis=1), 1e-12)[:, None]
    return a, b, out_n


def prism_walls(points: np.ndarray, spacing_m: float, near_m: float = 0.015,
                seen_empty_fn: Callable[[np.ndarray], np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Vertical walls over the outline of the points' footprint (`footprint_edges`, concavities the camera saw
    through by seen_empty_fn left open), each up to WALL_TOP_MARGIN_M below the highest point within near_m [m]
    of it in plan, sampled every spacing_m [m]. Returns points (M, 3), normals (M, 3)."""
    a, b, out_n = footprint_edges(points, seen_empty_fn, near_m)
    if len(a) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3))
    seg = b - a
    length = np.linalg.norm(seg, axis=1)
    counts = np.maximum(1, np.ceil(length / spacing_m).astype(int))
    e = np.repeat(np.arange(len(seg)), counts)
    t = (np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts) + 0.5) / counts[e]
    base = a[e] + t[:, None] * seg[e]
    hits = cKDTree(points[:, :2]).query_ball_point(base, near_m)
    top = np.array([points[h, 2].max() if h else points[:, 2].max() for h in hits])
    levels = np.arange(MIN_Z_M + spacing_m / 2, top.max() + 1e-9, spacing_m)
    keep = levels[None, :] <= top[:, None] - WALL_TOP_MARGIN_M
    bi, li = np.nonzero(keep)
    p = np.column_stack([base[bi], levels[li]])
    n = np.column_stack([out_n[e[bi]], np.zeros(len(bi))])
    return p, n


FREE_TOL_M = 0.005  # a hidden point this much (plus 3 σ of depth noise) in front of the depth seen is in empty space
FREE_WINDOW_PX = 5  # ... the nearest depth over this window: at a silhouette, depth and mask disagree by a pixel or two


def _in_image(points_world: np.ndarray, shape: tuple[int, int], K: np.ndarray, T_cam_from_world: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Which points (N, 3) [m, world] project into an image of shape (H, W) (N,) bool, and for those their
    pixel columns, rows (int) and depths [m]."""
    p = transform_points(T_cam_from_world, points_world) if len(points_world) else np.zeros((0, 3))
    uv = np.round(project(p, K)) if len(p) else np.zeros((0, 2))
    H, W = shape
    ok = (p[:, 2] > 0) & np.all(np.isfinite(uv), axis=1)
    ok[ok] = (uv[ok, 0] >= 0) & (uv[ok, 0] < W) & (uv[ok, 1] >= 0) & (uv[ok, 1] < H)
    return ok, uv[ok, 0].astype(int), uv[ok, 1].astype(int), p[ok, 2]


def seen_empty(points_world: np.ndarray, depth_m: np.ndarray, K: np.ndarray, T_cam_from_world: np.ndarray
               ) -> np.ndarray:
    """(N,) bool: points (N, 3) [m, world] in space the camera saw through: in front, by FREE_TOL_M + 3 σ,
    of the nearest valid depth (H, W) [m] within FREE_WINDOW_PX of their pixel (intrinsics K (3, 3)).
    Points outside the image or over missing depth are not known to be empty."""
    out = np.zeros(len(points_world), bool)
    ok, u, v, z = _in_image(points_world, depth_m.shape, K, T_cam_from_world)
    if not ok.any():
        return out
    H, W = depth_m.shape
    r = FREE_WINDOW_PX // 2
    lo_u, hi_u, lo_v, hi_v = max(0, u.min() - r), min(W, u.max() + r + 1), max(0, v.min() - r), min(H, v.max() + r + 1)
    crop = depth_m[lo_v:hi_v, lo_u:hi_u]
    near = minimum_filter(np.where(np.isfinite(crop) & (crop > 0), crop, np.inf), size=FREE_WINDOW_PX)
    z_seen = near[v - lo_v, u - lo_u]
    known = np.isfinite(z_seen)
    z_seen = np.where(known, z_seen, 0.0)
    out[ok] = known & (z < z_seen - FREE_TOL_M - 3 * noise_sigma_m(z_seen))
    return out


# The axis of a solid of revolution lies in the plane through the camera that halves its outline: an outline
# off-centre by more than this (or ASYM_FRAC of the radius) on most heights belongs to another shape.
ASYM_MIN_M = 0.008
ASYM_FRAC = 0.15
SIL_BIN_M = 0.01


def _bin_radii(points: np.ndarray, side_p: np.ndarray, centre_xy: np.ndarray) -> list[tuple[int, float]]:
    """(height bin, radius [m]) per SIL_BIN_M bin holding 5 side points (S, 3) and 5 points (N, 3): the side
    points' RMS distance from the vertical axis through centre_xy (2,)."""
    rho = np.linalg.norm(side_p[:, :2] - centre_xy, axis=1)
    b_side = np.floor(side_p[:, 2] / SIL_BIN_M).astype(np.int64)
    b_all = np.floor(points[:, 2] / SIL_BIN_M).astype(np.int64)
    return [(int(b), float(np.sqrt(np.mean(rho[b_side == b] ** 2)))) for b in np.unique(b_side)
            if (b_side == b).sum() >= 5 and (b_all == b).sum() >= 5]


def outline_centred(points: np.ndarray, side_p: np.ndarray, centre_xy: np.ndarray, viewpoint: np.ndarray,
                    seen_behind_fn: Callable[[np.ndarray], np.ndarray] | None = None) -> bool:
    """Whether the solid of revolution about the vertical axis through centre_xy (2,) [m] that the side points
    side_p (S, 3) fix (`_bin_radii`) has, seen from viewpoint (3,), the outline of the object's points (N, 3)
    [m, world]: in the median height bin its axis off the middle of their angular extent (about the camera, in
    plan) by at most max(ASYM_MIN_M, ASYM_FRAC · radius). A circle fitted to one face of a flattened bottle or
    a box's rounded corner puts the axis off-centre, its silhouette reaching past the one the camera saw. Bins
    whose predicted outline on the short side is behind another surface (`seen_behind_fn`: a neighbour hides
    it) do not count; with the camera inside the radius in plan there is no outline to compare."""
    bins = _bin_radii(points, side_p, centre_xy)
    u = centre_xy - viewpoint[:2]
    dist = float(np.linalg.norm(u))
    if not bins or dist <= max(r for _, r in bins):
        return True
    u /= dist
    lat = np.array([-u[1], u[0]])
    b_all = np.floor(points[:, 2] / SIL_BIN_M).astype(np.int64)
    offsets, tips, radii = [], [], []
    for b, r in bins:
        q = points[b_all == b]
        rel = q[:, :2] - viewpoint[:2]
        ang = np.arctan2(rel @ lat, rel @ u)  # lateral angle about the camera, 0 towards the axis
        half = np.arcsin(r / dist)
        off = (dist * (half - ang.max()) - dist * (half + ang.min())) / 2  # > 0: reaching past on the +lat side
        sa, sg = r / dist, 1.0 if off > 0 else -1.0
        tips.append(np.r_[centre_xy + r * (-sa * u + sg * np.sqrt(1 - sa * sa) * lat), q[:, 2].mean()])
        offsets.append(abs(off))
        radii.append(r)
    counted = np.ones(len(offsets), bool) if seen_behind_fn is None else ~seen_behind_fn(np.asarray(tips))
    if not counted.any():
        return True
    excess = np.asarray(offsets)[counted] - np.maximum(ASYM_MIN_M, ASYM_FRAC * np.asarray(radii)[counted])
    return bool(np.median(excess) <= 0)


def mirrored(points: np.ndarray, normals: np.ndarray, viewpoint: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Copies of points and unit normals (N, 3) mirrored about the vertical plane facing the camera (its
    normal the horizontal direction from viewpoint (3,) to the points' centroid) through the rearmost point:
    the hidden back of an object symmetric front to back (a bottle, a flattened can), at least as deep as
    what was seen of it. Returns (N, 3), (N, 3)."""
    m = points[:, :2].mean(0) - viewpoint[:2]
    m = np.r_[m / max(float(np.linalg.norm(m)), 1e-12), 0.0]
    d = points @ m
    return points + 2 * (d.max() - d)[:, None] * m, normals - 2 * (normals @ m)[:, None] * m


def seen_behind(points_world: np.ndarray, depth_m: np.ndarray, K: np.ndarray, T_cam_from_world: np.ndarray
                ) -> np.ndarray:
    """(N,) bool: points (N, 3) [m, world] behind a surface the camera measured: the valid depth (H, W) [m] at
    their pixel (intrinsics K (3, 3)) nearer than them by FREE_TOL_M + 3 σ. Outside the image: False."""
    out = np.zeros(len(points_world), bool)
    ok, u, v, z = _in_image(points_world, depth_m.shape, K, T_cam_from_world)
    z_seen = depth_m[v, u]
    known = np.isfinite(z_seen) & (z_seen > 0)
    z_seen = np.where(known, z_seen, 0.0)
    out[ok] = known & (z_seen < z - FREE_TOL_M - 3 * noise_sigma_m(z_seen))
    return out


def complete_object(points: np.ndarray, viewpoint: np.ndarray, spacing_m: float = 0.004,
                    seen_empty_fn: Callable[[np.ndarray], np.ndarray] | None = None,
                    seen_behind_fn: Callable[[np.ndarray], np.ndarray] | None = None,
                    outside_fn: Callable[[np.ndarray], np.ndarray] | None = None) -> ObjectCloud:
    """An object's observed points (N, 3) [m, world] with reliable normals, plus the hidden side of the
    fitted primitive wherever no reliable measurement is near or the surface faces away from the camera,
    and not where `seen_empty_fn` (world points (M, 3) → (M,) bool, e.g. `seen_empty`) says the camera saw
    through. viewpoint: the camera centre (3,) in the world frame.

    Sides on a vertical axis (a circle or their normals) make a revolution where its outline is the one seen
    (`outline_centred`, which asks `seen_behind_fn`, e.g. `seen_behind`, where another surface hides it); a
    curved face whose circle is off-centre of the
    outline is mirrored to the back (`mirrored`: a bottle's flattened body), its copies kept only where
    `outside_fn` ((M, 3) → (M,) bool) does not put them outside the object's outline in the image (the mirror's
    plane is a guess: what the outline bounds is all it can be); anything else is a prism, its footprint left
    open over the concavities `seen_empty_fn` says the camera saw through (`footprint_edges`)."""
    pts = points[points[:, 2] > MIN_Z_M]
    n, ok = local_normals(pts, viewpoint)
    obs_p, obs_n = pts[ok], n[ok]
    centre = None
    if len(obs_p):
        centre = fit_vertical_axis(obs_p, obs_n)
        centre = axis_from_normals(obs_p, obs_n) if centre is None else centre
    side_p = obs_p[np.abs(obs_n[:, 2]) < 0.7]
    primitive = "prism"
    if centre is not None:
        primitive = "revolution" if outline_centred(pts, side_p, centre, viewpoint, seen_behind_fn) else "mirror"
    if primitive == "revolution":
        hid_p, hid_n = revolve(obs_p, outer_normals(obs_p, obs_n, centre), centre)
    elif primitive == "mirror":
        hid_p, hid_n = mirrored(obs_p, obs_n, viewpoint)
    else:
        hid_p, hid_n = (prism_walls(pts, spacing_m, seen_empty_fn=seen_empty_fn) if len(pts) >= 3
                        else (np.zeros((0, 3)), np.zeros((0, 3))))
        primitive = "prism" if len(hid_p) else "none"
    if len(hid_p):
        facing_away = np.einsum("ij,ij->i", hid_n, viewpoint - hid_p) < 0
        far = cKDTree(obs_p).query(hid_p)[0] > 2 * spacing_m if len(obs_p) else np.ones(len(hid_p), bool)
        sel = (facing_away | far) & (hid_p[:, 2] > MIN_Z_M)
        if seen_empty_fn is not None and sel.any():
            sel[sel] = ~seen_empty_fn(hid_p[sel])
        if primitive == "mirror" and outside_fn is not None and sel.any():
            sel[sel] = ~outside_fn(hid_p[sel])
        hid_p, hid_n = voxel_down_normals(hid_p[sel], hid_n[sel], spacing_m)
    supported = np.ones(len(hid_p), bool)
    if primitive == "prism":
        supported = prism_support(hid_p, obs_p, obs_n, pts, n)
    P = np.concatenate([obs_p, hid_p])
    Nn = np.concatenate([obs_n, hid_n])
    observed = np.concatenate([np.ones(len(obs_p), bool), np.zeros(len(hid_p), bool)])
    return ObjectCloud(P, Nn, observed, primitive, np.concatenate([np.ones(len(obs_p), bool), supported]))


def outside_outline(points_world: np.ndarray, mask: np.ndarray, depth_m: np.ndarray, K: np.ndarray,
                    T_cam_from_world: np.ndarray, grow_px: int = 2) -> np.ndarray:
    """(N,) bool: points (N, 3) [m, world] projecting outside an object's mask (H, W) bool grown by grow_px
    (its outline is a pixel or two off) and not behind a surface measured there (`seen_behind` on depth_m):
    the camera would have seen them as part of the object. Points outside the image: False."""
    from scipy.ndimage import binary_dilation

    out = np.zeros(len(points_world), bool)
    ok, u, v, _ = _in_image(points_world, mask.shape, K, T_cam_from_world)
    out[ok] = ~binary_dilation(mask, iterations=grow_px)[v, u]
    return out & ~seen_behind(points_world, depth_m, K, T_cam_from_world)


def prism_support(hidden: np.ndarray, obs_p: np.ndarray, obs_n: np.ndarray, points: np.ndarray,
                  normals: np.ndarray, near_m: float = SUPPORT_M) -> np.ndarray:
    """(M,) bool: hidden prism-wall points (M, 3) [m] that the measurements pin down, within near_m in plan of
    either a reliable upward-facing point (obs_p, obs_n (K, 3)): the top face's far edge marks the back wall;
    or of a measured side point (points, normals (N, 3), reliable or not: a side seen at a grazing angle
    counts) at most near_m above or below it: the side was measured out to that wall at that height. A hull
    edge spanning unseen space (behind a round object, or an occluded top) has neither near it."""
    out = np.zeros(len(hidden), bool)
    if len(hidden) == 0:
        return out
    top = obs_n[:, 2] > 0.9 if len(obs_n) else np.zeros(0, bool)
    if top.any():
        out |= cKDTree(obs_p[top, :2]).query(hidden[:, :2])[0] <= near_m
    side = normals[:, 2] <= 0.9
    if side.any():
        out |= cKDTree(points[side]).query(hidden, distance_upper_bound=near_m * np.sqrt(2), p=np.inf)[0] <= near_m
    return out
