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


def holdable(mask: np.ndarray, depth_m: np.ndarray, K: np.ndarray, T_world_from_cam: np.ndarray
             ) -> tuple[bool, float]:
    """Whether an 80 mm parallel gripper can hold the object of mask (H, W) bool, and its narrowest horizontal
    extent [m]: the short side of the min-area rectangle of its eroded core's footprint (core points on the
    table left out) at most MAX_OPENING_M − HOLD_MARGIN_M, with depth on MIN_INTERIOR_DEPTH of the mask's
    interior (the mask eroded as `core_mask`; else transparent, black or shiny) and MIN_CORE_PX core pixels."""
    from bopask.perception.cloud import valid_depth

    ok = mask & valid_depth(depth_m)
    z = float(np.median(depth_m[ok])) if ok.any() else 1.0
    interior = ndimage.binary_erosion(mask, iterations=erosion_px(z, K[0, 0]))
    seen = float((interior & valid_depth(depth_m)).sum() / max(interior.sum(), 1))
    core_w = core_world(mask, depth_m, K, T_world_from_cam)
    if len(core_w) < MIN_CORE_PX or seen < MIN_INTERIOR_DEPTH:
        return False, float(min_area_rect(core_w[:, :2])[0][0]) if len(core_w) >= 3 else 0.0
    narrow = float(min_area_rect(core_w[:, :2])[0][0])
    return narrow <= MAX_OPENING_M - HOLD_MARGIN_M, narrow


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
        can, narrow = holdable(m, cap.depth_m, cap.K, T_world_from_cam)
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
