"""Independent truths on real captures (../shared/data/real), shared by tests/test_real_*.py and
bench/bench_real.py: the eroded mask core, its extents, a careful table-plane fit and the contact test of a
grasp. None of them calls the code under test (they run on the code of any commit)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import ndimage
from scipy.spatial import ConvexHull, cKDTree

MAX_OPENING_M = 0.08  # Franka Hand
HOLD_MARGIN_M = 0.005  # an object a gripper can hold leaves its fingers this much of the stroke
NORMAL_CONE_DEG = 35.0
# A sensor sees an opaque surface nearly everywhere inside its mask (ClearGrasp's painted copies: 95%);
# transparent, black or shiny ones leave a quarter or more empty (ClearGrasp's transparent: 71%).
MIN_INTERIOR_DEPTH = 0.85
MIN_CORE_PX = 20


def frames(root: Path) -> list[tuple[str, Path]]:
    """(source, capture folder) of every capture under root, sorted."""
    return sorted((p.parent.parent.name, p.parent) for p in root.glob("*/*/camera.json"))


def erosion_px(depth_m: float, fx: float, width_m: float = 0.004) -> int:
    """Pixels [px] spanning width_m [m] at depth_m [m]: the mask erosion that drops a border of ~4 mm at
    any range and focal length (at least 2 px: masks are often a pixel or two off)."""
    return max(2, int(np.ceil(fx * width_m / max(depth_m, 1e-3))))


def core_mask(mask: np.ndarray, depth_m: np.ndarray, fx: float) -> np.ndarray:
    """The eroded core (H, W) bool of a mask (H, W) bool with valid depth: its border pixels, where real
    depth mixes object and background, removed."""
    from bopask.perception.cloud import flying_pixels, valid_depth

    z = float(np.median(depth_m[mask & valid_depth(depth_m)])) if np.any(mask & valid_depth(depth_m)) else 1.0
    core = ndimage.binary_erosion(mask, iterations=erosion_px(z, fx))
    return core & valid_depth(depth_m) & ~flying_pixels(depth_m)


def min_area_rect(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-area rectangle of points (N, 2) [m]: its side lengths (2,) sorted and unit axes (2, 2)."""
    if len(xy) < 3:
        return np.zeros(2), np.eye(2)
    try:
        hull = xy[ConvexHull(xy).vertices]
    except Exception:  # collinear footprint
        return np.sort(np.ptp(xy, 0)), np.eye(2)
    best = None
    for e in np.diff(np.vstack([hull, hull[:1]]), axis=0):
        u = e / max(np.linalg.norm(e), 1e-12)
        ax = np.array([u, [-u[1], u[0]]])
        s = np.ptp(hull @ ax.T, 0)
        if best is None or s.prod() < best[0].prod():
            best = (s, ax)
    order = np.argsort(best[0])
    return best[0][order], best[1][order]


ON_TABLE_M = 0.005  # core points this close to the table are the table seen inside a loose mask


def core_world(mask: np.ndarray, depth_m: np.ndarray, K: np.ndarray, T_world_from_cam: np.ndarray) -> np.ndarray:
    """The eroded core's points (N, 3) [m, world], those on the table (ON_TABLE_M) left out."""
    from bopask.geometry import backproject, transform_points

    p = transform_points(T_world_from_cam, backproject(depth_m, K, core_mask(mask, depth_m, K[0, 0]))[0])
    return p[p[:, 2] > ON_TABLE_M]


def extents(points_world: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """(3,) [m]: the points' (N, 3) spans along the two table axes (2, 2) and their top above the table."""
    if len(points_world) == 0:
        return np.zeros(3)
    s = np.ptp(points_world[:, :2] @ axes.T, 0)
    return np.array([s[0], s[1], max(float(points_world[:, 2].max()), 0.0)])


TABLE_REGIONS = Path(__file__).parent / "data" / "real_table_regions.json"
TUKEY_C = 4.685  # Tukey's biweight at 95% efficiency, in robust σ


def tukey_plane(points: np.ndarray, n: np.ndarray, d: float, iters: int = 20) -> tuple[np.ndarray, float]:
    """Tukey-biweight IRLS plane (unit normal (3,), d [m]) of points (N, 3) [m] from a start plane (n, d):
    residuals beyond TUKEY_C robust σ weigh nothing, so object bases and mixed pixels drop out."""
    for _ in range(iters):
        r = points @ n + d
        c = TUKEY_C * max(1.4826 * float(np.median(np.abs(r))), 1e-4)
        w = np.clip(1.0 - (r / c) ** 2, 0.0, None) ** 2
        mu = (points * w[:, None]).sum(0) / w.sum()
        q = points - mu
        n = np.linalg.eigh((q * w[:, None]).T @ q)[1][:, 0]
        d = -float(n @ mu)
    return n, d


def _towards_camera(n: np.ndarray, d: float) -> tuple[np.ndarray, float]:
    return (n, d) if d > 0 else (-n, -d)


def region_table_fit(depth_m: np.ndarray, K: np.ndarray, polygons: list) -> tuple[np.ndarray, float]:
    """The table plane (unit normal (3,) towards the camera, d [m]: n·p + d = 0) of a hand-checked table
    region: polygons [[[u, v], ...], ...] [px] drawn on the RGB image inside the table's top, clear of objects,
    rims and shadows; a plain least-squares plane of their valid, non-flying pixels, then Tukey IRLS."""
    from PIL import Image, ImageDraw

    from bopask.geometry import backproject
    from bopask.perception.cloud import flying_pixels, valid_depth

    img = Image.new("L", depth_m.shape[::-1], 0)
    for poly in polygons:
        ImageDraw.Draw(img).polygon([tuple(q) for q in poly], fill=1)
    pts, _ = backproject(depth_m, K, (np.asarray(img) > 0) & valid_depth(depth_m) & ~flying_pixels(depth_m))
    mu = pts.mean(0)
    n = np.linalg.svd(pts - mu, full_matrices=False)[2][2]
    return _towards_camera(*tukey_plane(pts, n, -float(n @ mu)))


def careful_table_fit(depth_m: np.ndarray, K: np.ndarray, n_est: np.ndarray, d_est: float,
                      exclude: np.ndarray, seed: int = 0) -> tuple[np.ndarray, float]:
    """The table plane (unit normal (3,) towards the camera, d [m]: n·p + d = 0) refit on the
    full-resolution table pixels (within 2 cm of the estimate, outside `exclude` (H, W) bool): a seeded
    RANSAC over uniform triplets (numpy: the same plane on every run and thread count) at 2.5 σ of the sensor
    noise at the table's median range (σ = 1.5 mm · z², floored at 1 mm), then Tukey IRLS from its inliers'
    least-squares plane."""
    from bopask.geometry import backproject
    from bopask.perception.cloud import flying_pixels, valid_depth

    keep = valid_depth(depth_m) & ~flying_pixels(depth_m) & ~exclude
    pts, _ = backproject(depth_m, K, keep)
    pts = pts[np.abs(pts @ n_est + d_est) < 0.02]
    z = float(np.median(np.linalg.norm(pts, axis=1)))
    thr = 2.5 * max(0.001, 0.0015 * z * z)
    rng = np.random.default_rng(seed)
    tri = pts[rng.integers(0, len(pts), (2000, 3))]
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    ok = np.linalg.norm(nrm, axis=1) > 1e-9
    nrm = nrm[ok] / np.linalg.norm(nrm[ok], axis=1)[:, None]
    dd = -np.einsum("ij,ij->i", nrm, tri[ok, 0])
    sub = pts[rng.choice(len(pts), min(20000, len(pts)), replace=False)]
    best = int(np.argmax((np.abs(sub @ nrm.T + dd) < thr).sum(0)))
    p = pts[np.abs(pts @ nrm[best] + dd[best]) < thr]
    mu = p.mean(0)
    n = np.linalg.svd(p - mu, full_matrices=False)[2][2]
    return _towards_camera(*tukey_plane(pts, n, -float(n @ mu)))


def table_truth(folder: Path, cap, n_est: np.ndarray, d_est: float) -> tuple[np.ndarray, float, str]:
    """The table plane (n (3,) towards the camera, d [m]) of a capture (`io.capture.Capture` of folder) and how
    it was found: "region" (its hand-checked table region in TABLE_REGIONS, independent of the estimate), else
    "refit" (careful_table_fit within 2 cm of the estimate n_est·p + d_est = 0, the masks' objects (mask.png,
    union masks) dilated 5 px left out; ClearGrasp on its opaque ground-truth depth)."""
    import json

    from PIL import Image

    opaque = folder / "depth_opaque.npy"
    depth = np.load(opaque).astype(np.float32) if opaque.is_file() else cap.depth_m
    depth = np.where(np.isfinite(depth) & (depth > 0), depth, 0)
    key = f"{folder.parent.name}/{folder.name}"
    regions = json.loads(TABLE_REGIONS.read_text())
    if key in regions:
        return (*region_table_fit(depth, cap.K, regions[key]), "region")
    excl = np.zeros(depth.shape, bool)
    for name in ("objects_union_mask.png", "transparent_objects_union_mask.png"):
        if (folder / name).is_file():
            excl |= np.asarray(Image.open(folder / name)) > 0
    if cap.instance_mask is not None:
        excl |= cap.instance_mask > 0
    return (*careful_table_fit(depth, cap.K, n_est, d_est, ndimage.binary_dilation(excl, iterations=5)), "refit")


def world_error(folder: Path, cap, T_world_from_cam: np.ndarray
                ) -> tuple[float, float, str, tuple[np.ndarray, float]]:
    """(up-vector error [deg], camera-height error [m], truth kind and table plane (n, d) of `table_truth`)
    of an estimated T_world_from_cam (4, 4) of the capture cap in folder."""
    T_wc = np.asarray(T_world_from_cam, float)
    n_est, d_est = T_wc[2, :3], float(T_wc[2, 3])  # world z in the camera frame; the camera's height
    n_t, d_t, how = table_truth(folder, cap, n_est, d_est)
    return angle_deg(n_t, n_est), abs(d_t - d_est), how, (n_t, d_t)


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(abs(a @ b) / np.linalg.norm(a) / np.linalg.norm(b), -1, 1))))


def contact_ok(c_cam: np.ndarray, axis: np.ndarray, core_pts: np.ndarray, core_nrm: np.ndarray, tree: cKDTree,
               mask: np.ndarray, depth_m: np.ndarray, K: np.ndarray, n_tab: np.ndarray, d_tab: float,
               span_m: float) -> bool:
    """A contact (3,) [m, camera] on the object: near its eroded-core cloud (core_pts (N, 3), normals core_nrm
    (N, 3); 3 px footprint, at least 5 mm, plus the erosion band) with a measured normal there within 35° of
    the closing axis (3,), or, farther than the footprint from it, hidden: projecting into the mask (dilated 2 px), behind the eroded core's
    surface there (or where depth is missing) by at most the object's span span_m [m], and above the table."""
    z = c_cam[2]
    # The erosion strips a wall's top band too: there the nearest core point is on the top face, the wall's
    # own points lie up to an erosion band further.
    tol = max(0.005, 3 * z / K[0, 0])
    near = tree.query_ball_point(c_cam, tol + erosion_px(z, K[0, 0]) * z / K[0, 0])
    if any(angle_deg(core_nrm[j], axis) <= NORMAL_CONE_DEG for j in near):
        return True
    if tree.query(c_cam)[0] <= tol:
        return False
    u, v = (K @ c_cam / z)[:2]
    ui, vi = int(round(u)), int(round(v))
    H, W = mask.shape
    if not (0 <= ui < W and 0 <= vi < H) or not mask[max(0, vi - 2):vi + 3, max(0, ui - 2):ui + 3].any():
        return False
    above = c_cam @ n_tab + d_tab > -0.003
    # Mask-border pixels carry the background's depth: compare with the eroded core's pixel nearest in the image.
    uv = core_pts[:, :2] / core_pts[:, 2:] * K[[0, 1], [0, 1]] + K[[0, 1], [2, 2]]
    d_obs = 0.0 if depth_m[vi, ui] <= 0 else core_pts[np.argmin(np.sum((uv - [u, v]) ** 2, 1)), 2]
    behind = d_obs <= 0 or (z >= d_obs - tol and z - d_obs <= span_m)
    return bool(above and behind)


# A box model of the Franka Hand [m] (its published dimensions, independent of bopask.grasp): two fingers of
# 12 mm (closing axis) x 20 mm x 45 mm (approach) and the hand body behind them, 204 x 63 x 58 mm.
FINGER_M = (0.012, 0.020, 0.045)
PALM_M = (0.204, 0.063, 0.058)
HAND_CLEARANCE_M = 0.005  # the fingers open this much beyond the object on each side while moving in
TABLE_GAP_M = 0.002  # no part of the hand lower than this over the table
PAST_WIDEST_M = 0.002  # what lies beyond the fingertips stays within the pads' span to this
COLUMN_STEP_M = 0.005  # neighbour points extended down to the table at this spacing
CENTRE_GRID_M = 0.02  # hand centres: one per cell of this grid over the core's footprint, and its centroid
TIP_DEPTHS = 12  # fingertip depths tried through the object along each approach
REACH_M = 0.25  # neighbour points farther than this in plan from the object's footprint cannot touch the hand


def _rot(axis: np.ndarray, deg: float) -> np.ndarray:
    """Rotation (3, 3) by deg [deg] about the unit vector axis (3,) (Rodrigues)."""
    a = np.deg2rad(deg)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * k @ k


def hand_frames(az_step_deg: float = 10.0, tilts_deg=(0, 10, 20, 30, 40, 50, 60, 70, 80, 90)) -> list[np.ndarray]:
    """Hand orientations (3, 3) [world from hand: columns closing axis x, finger-width axis y, approach z
    (into the object)]: closing axes every az_step_deg round the vertical, the approach tilted from straight
    down about the closing axis (either way) and about the width axis (either way) by tilts_deg."""
    out = []
    for az in np.arange(0.0, 180.0, az_step_deg):
        x = np.array([np.cos(np.deg2rad(az)), np.sin(np.deg2rad(az)), 0.0])
        base = np.stack([x, np.cross([0.0, 0.0, -1.0], x), [0.0, 0.0, -1.0]], 1)
        for t in sorted({s * t for t in tilts_deg for s in (1, -1)}):
            out.append(_rot(x, t) @ base)
            if t:
                y = base[:, 1]
                out.append(_rot(y, t) @ base)
    return out


def _in_box(q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(P, N) bool: points q (N, 3) inside each of P axis-aligned boxes lo, hi (P, 3) of their frame."""
    return np.all((q[None] >= lo[:, None]) & (q[None] <= hi[:, None]), axis=2)


def blocked_by_neighbours(mask: np.ndarray, depth_m: np.ndarray, K: np.ndarray, T_world_from_cam: np.ndarray,
                          others: np.ndarray) -> bool:
    """Whether every hand pose that straddles the object of mask (H, W) bool, clear of the table, meets the
    measured points of what stands beside it; False when no neighbour point is within reach or no pose
    straddles it clear of the table (the table, not a neighbour, is then what limits the hand).

    A brute-force sweep (`hand_frames`: closing axes every 10 deg, approaches tilted 0-90 deg in 10 deg steps both
    ways about both hand axes) of the box hand above (FINGER_M, PALM_M): at a core point in each CENTRE_GRID_M
    cell of the eroded core's footprint (and its centroid), the fingertips at TIP_DEPTHS depths through the
    object along the approach (a sparser sweep, 5 cm and 15 deg, missed the banana's free poses). A pose
    straddles when core points lie between the finger pads and none beyond the fingertips lies outside
    their span (by PAST_WIDEST_M: the tips are past the object's widest part there), and the outermost
    core points on each side (within 3 mm) include one whose normal is within NORMAL_CONE_DEG of the closing
    axis (a face the pads can squeeze) or within 30 deg of vertical (a top face's edge, the wall under it
    unseen); it is centred across them, opened
    HAND_CLEARANCE_M beyond them on each side (at most MAX_OPENING_M), no core point is in the hand body
    (the object is not taller than the fingers reach) and no box is lower than TABLE_GAP_M. Neighbour
    points: valid, non-flying depth more than ON_TABLE_M above the table, outside the mask grown by twice its
    erosion (its smeared edge) and inside `others` (H, W) bool (the pixels allowed to block), each extended
    straight down to the table (objects stand on it: under a measured top there is the object, not free space)."""
    from bopask.geometry import backproject, transform_points
    from bopask.perception.cloud import estimate_normals, flying_pixels, valid_depth

    core_w = core_world(mask, depth_m, K, T_world_from_cam)
    if len(core_w) < 3:
        return False
    z_med = float(np.median(depth_m[mask & valid_depth(depth_m)]))
    band = ndimage.binary_dilation(mask, iterations=2 * erosion_px(z_med, K[0, 0]))
    nb = transform_points(T_world_from_cam, backproject(
        depth_m, K, others & ~band & valid_depth(depth_m) & ~flying_pixels(depth_m))[0])
    nb = nb[nb[:, 2] > ON_TABLE_M]
    if len(nb):
        nb = nb[cKDTree(core_w[:, :2]).query(nb[:, :2])[0] <= REACH_M]
    if len(nb) == 0:
        return False
    # 3 mm voxels: each holds its measured points' centroid (the sweep's cost, not its answer, depends on it).
    vox = lambda p, e: np.unique(np.floor(p / e).astype(np.int64), axis=0, return_inverse=True)[1].ravel()  # noqa: E731
    def down(p, e=0.003):
        inv = vox(p, e)
        cnt = np.bincount(inv)
        return np.stack([np.bincount(inv, p[:, i]) / cnt for i in range(3)], 1)
    obj, nb = down(core_w), down(nb)
    # What stands on the table is solid under its measured top (a 2.5-D scene): each point extends to the table.
    steps = np.arange(0.0, float(nb[:, 2].max()), COLUMN_STEP_M)
    col = nb[:, None, :] - steps[None, :, None] * np.array([0.0, 0.0, 1.0])
    nb = down(col[col[:, :, 2] > ON_TABLE_M], COLUMN_STEP_M)
    cam_w = np.asarray(T_world_from_cam, float)[:3, 3]
    obj_n = estimate_normals(obj, k=20, radius=0.01, towards=cam_w)
    cone = np.cos(np.deg2rad(NORMAL_CONE_DEG))
    rim = np.abs(obj_n[:, 2]) >= np.cos(np.deg2rad(30.0))  # a top face's edge: the wall under it is unseen
    cell = np.floor(core_w[:, :2] / CENTRE_GRID_M).astype(np.int64)
    _, first = np.unique(cell, axis=0, return_index=True)
    centres = np.vstack([core_w[first], core_w.mean(0)])
    fx, fy, fl = FINGER_M
    px, py, pz = PALM_M
    straddles = False
    for R in hand_frames():
        q_obj, q_nb, n_x = obj @ R, nb @ R, obj_n @ R[:, 0]  # hand axes (closing x, width y, approach z)
        for c in centres @ R:
            zs = q_obj[:, 2] - c[2]
            for tip in np.linspace(zs.min() + 0.005, zs.max() + 0.005, TIP_DEPTHS):
                o = np.array([c[0], c[1], c[2] + tip])  # fingertip centre, hand axes
                d = q_obj - o
                slab = (np.abs(d[:, 1]) <= fy / 2) & (d[:, 2] >= -fl) & (d[:, 2] <= 0)
                if slab.sum() < 3:
                    continue
                lo_x, hi_x = d[slab, 0].min(), d[slab, 0].max()
                half = (hi_x - lo_x) / 2 + HAND_CLEARANCE_M
                beyond = (np.abs(d[:, 1]) <= fy / 2) & (d[:, 2] > 0)
                if 2 * half > MAX_OPENING_M or (beyond.any() and (d[beyond, 0].min() < lo_x - PAST_WIDEST_M
                                                                   or d[beyond, 0].max() > hi_x + PAST_WIDEST_M)):
                    continue  # too wide, or the pads squeeze a slope that widens past the tips: no hold
                side_lo, side_hi = slab & (d[:, 0] <= lo_x + 0.003), slab & (d[:, 0] >= hi_x - 0.003)
                face = (np.abs(n_x) >= cone) | rim
                if not (face[side_lo].any() and face[side_hi].any()):
                    continue  # a side seen facing away from the closing axis: the pads would slip off it
                o[0] += (lo_x + hi_x) / 2
                lo = np.array([[half, -fy / 2, -fl], [-half - fx, -fy / 2, -fl], [-px / 2, -py / 2, -fl - pz]])
                hi = np.array([[half + fx, fy / 2, 0], [-half, fy / 2, 0], [px / 2, py / 2, -fl]])
                lo, hi = lo + o, hi + o
                if _in_box(q_obj, lo[2:], hi[2:]).any():
                    continue  # the object reaches into the hand body: the fingers cannot go this deep
                corners = np.stack(np.meshgrid(*[[0, 1]] * 3, indexing="ij"), -1).reshape(-1, 3)
                world_z = np.einsum("pkj,j->pk", np.where(corners[None] == 0, lo[:, None], hi[:, None]), R[2])
                if world_z.min() < TABLE_GAP_M:
                    continue
                straddles = True
                gap_lo = np.array([[-half, -fy / 2, -fl]]) + o
                gap_hi = np.array([[half, fy / 2, 0]]) + o
                if not (_in_box(q_nb, lo, hi).any() or _in_box(q_nb, gap_lo, gap_hi).any()):
                    return False
    return straddles


def holdable(mask: np.ndarray, depth_m: np.ndarray, K: np.ndarray, T_world_from_cam: np.ndarray,
             others: np.ndarray | None = None) -> tuple[bool, float]:
    """Whether an 80 mm parallel gripper can hold the object of mask (H, W) bool, and its narrowest horizontal
    extent [m]: the short side of the min-area rectangle of its eroded core's footprint (core points on the
    table left out) at most MAX_OPENING_M − HOLD_MARGIN_M, with depth on MIN_INTERIOR_DEPTH of the mask's
    interior (the mask eroded as `core_mask`; else transparent, black or shiny) and MIN_CORE_PX core pixels,
    and, given the pixels others (H, W) bool of everything else in the scene, not `blocked_by_neighbours`
    (the measured points beside it meet every hand pose that straddles it: it cannot be reached there)."""
    from bopask.perception.cloud import valid_depth

    ok = mask & valid_depth(depth_m)
    z = float(np.median(depth_m[ok])) if ok.any() else 1.0
    interior = ndimage.binary_erosion(mask, iterations=erosion_px(z, K[0, 0]))
    seen = float((interior & valid_depth(depth_m)).sum() / max(interior.sum(), 1))
    core_w = core_world(mask, depth_m, K, T_world_from_cam)
    if len(core_w) < MIN_CORE_PX or seen < MIN_INTERIOR_DEPTH:
        return False, float(min_area_rect(core_w[:, :2])[0][0]) if len(core_w) >= 3 else 0.0
    narrow = float(min_area_rect(core_w[:, :2])[0][0])
    if narrow > MAX_OPENING_M - HOLD_MARGIN_M:
        return False, narrow
    return others is None or not blocked_by_neighbours(mask, depth_m, K, T_world_from_cam, others), narrow


def grasp_records(cap, T_world_from_cam: np.ndarray, n_tab: np.ndarray, d_tab: float, objects: list[dict]
                  ) -> list[dict]:
    """Per masked instance of a capture (`load_capture`): {"id", "holdable", "narrowest_m", "grasps" (how
    many), "passing" (per top-5 grasp: both contacts pass `contact_ok`)}, from `grasps --json`'s objects
    (list of dicts) and a table plane n_tab (3,), d_tab [m] in the camera frame (n·p + d = 0)."""
    from bopask.geometry import backproject
    from bopask.perception.cloud import estimate_normals

    by_id = {o["id"]: o for o in objects}
    out = []
    for iid, m in masked_instances(cap):
        can, narrow = holdable(m, cap.depth_m, cap.K, T_world_from_cam, ~m)
        got = by_id.get(iid, {"grasps": []})["grasps"]
        passing = []
        if got:
            core_cam, _ = backproject(cap.depth_m, cap.K, core_mask(m, cap.depth_m, cap.K[0, 0]))
            span = float(np.linalg.norm(np.ptp(core_cam, 0))) if len(core_cam) else 0.0
            nrm, tree = estimate_normals(core_cam, k=20, radius=0.01), cKDTree(core_cam)
            for g in got[:5]:
                c = np.asarray(g["contacts_cam"])
                passing.append(all(contact_ok(c[k], c[1] - c[0], core_cam, nrm, tree, m, cap.depth_m, cap.K, n_tab,
                                              d_tab, span) for k in range(2)))
        out.append({"id": iid, "holdable": can, "narrowest_m": narrow, "grasps": len(got), "passing": passing,
                    "reason": by_id.get(iid, {}).get("reason")})
    return out


def best_iou(truth: np.ndarray, seg: np.ndarray) -> float:
    """Mask IoU of a true instance truth (H, W) bool with the segment of seg (H, W) int ids (0 = background)
    that overlaps it best (0 when none does)."""
    ids = [i for i in np.unique(seg[truth]) if i != 0]
    return max(((truth & (seg == i)).sum() / (truth | (seg == i)).sum() for i in ids), default=0.0)


TABLE_OBJECTS = Path(__file__).parent / "data" / "real_table_objects.json"


def annotated_alone(frame: str, instance_mask: np.ndarray) -> dict[str, bool] | None:
    """Per object annotated by hand on a capture without mask (tests/data/real_table_objects.json, key
    "<source>/<frame>": {name: [u, v]} [px], one pixel inside each object): whether an instance of
    instance_mask (H, W) int (0 = none) holds it and no other annotated object; None when none is annotated."""
    import json
    from collections import Counter

    marks = json.loads(TABLE_OBJECTS.read_text()).get(frame)
    if marks is None:
        return None
    hit = {name: int(instance_mask[v, u]) for name, (u, v) in marks.items()}
    count = Counter(i for i in hit.values() if i)
    return {name: bool(i) and count[i] == 1 for name, i in hit.items()}


def masked_instances(cap) -> list[tuple[int, np.ndarray]]:
    from bopask.perception.masks import instance_masks

    if cap.instance_mask is None:
        return []
    ids, masks = instance_masks(cap.instance_mask)
    return list(zip(ids, masks, strict=True))


def transparent_capture(folder: Path, tmp: Path) -> Path | None:
    """A copy of a ClearGrasp capture (links) whose mask.png holds the parts of the transparent union mask."""
    from PIL import Image

    union = folder / "transparent_objects_union_mask.png"
    if not union.is_file():
        return None
    lab, _ = ndimage.label(np.asarray(Image.open(union)) > 0)
    sizes = np.bincount(lab.ravel())
    keep = np.flatnonzero(sizes >= 200)
    keep = keep[keep > 0]
    out = tmp / folder.name
    out.mkdir(parents=True, exist_ok=True)
    for f in ("camera.json", "rgb.png", "depth.npy"):
        (out / f).symlink_to(folder / f)
    ids = np.zeros(lab.shape, np.uint8)
    for k, c in enumerate(keep, 1):
        ids[lab == c] = k
    Image.fromarray(ids).save(out / "mask.png")
    return out


def hidden_copy(src: Path, dst: Path) -> Path:
    """A copy of capture src without mask.png (and without anything but the capture layout's files)."""
    import shutil

    dst.mkdir(parents=True)
    for name in ("camera.json", "rgb.png", "depth.npy", "labels.json"):
        if (src / name).is_file():
            shutil.copy(src / name, dst / name)
    return dst
