"""Static layouts of a BOP scene: frames in which the objects keep their relative poses, registered
through the object poses, with one world frame per layout from all of its depth frames.

A frame joins a layout when every object it shares with the layout sits, after the best camera
registration, within `tol_m` of where the layout has it (bounding-box corners, modulo the object's
symmetries); otherwise it starts a new layout. Poses are kept in the layout's reference camera frame
(its first frame) until the world frame is known.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bopask.errors import FrameSkipped, InputError
from bopask.geometry import box_corners, invert_T, make_T, transform_points
from bopask.io.bop import BopDataset, Frame, T_world_from_cam, frame_key, with_sensor
from bopask.io.models import ModelInfo, ModelSet
from bopask.perception.cloud import VOXEL_M, fuse_views
from bopask.perception.masks import frame_masks, has_model
from bopask.scene import Layout, SceneObject, View
from bopask.world.models_plane import world_from_models
from bopask.world.plane import PlaneConfig, WorldEstimate, depth_points, world_from_cloud


@dataclass(frozen=True)
class LayoutConfig:
    """How frames are grouped into static layouts and how each layout gets its world frame."""

    tol_m: float = 0.01  # a shared object may move this much [m] (box corners) and the layout stays
    min_common: int = 2  # objects a frame must share with a layout to be registered to it
    use_given_world: bool = False  # use cam_R_w2c/cam_t_w2c where the dataset gives them
    max_depth_frames: int = 6  # depth frames fused per layout (evenly spread), for speed
    voxel_m: float = VOXEL_M  # of the fused scene cloud
    plane: PlaneConfig = field(default_factory=PlaneConfig)
    seed: int = 0


def _key_points(info: ModelInfo) -> tuple[np.ndarray, list[np.ndarray]]:
    """Points (P, 3) of a model frame whose positions define its pose, and the discrete symmetries to try.

    Continuous symmetry: the centre and two points on the axis (rotation about it moves none of them).
    """
    if info.symmetries_continuous:
        s = info.symmetries_continuous[0]
        axis = np.asarray(s["axis"], float)
        c = np.asarray(s["offset_m"], float)
        r = 0.5 * float(np.max(info.bbox_size_m))
        return np.stack([c, c + r * axis, c - r * axis]), [np.eye(4)]
    return box_corners(info.bbox_min_m, info.bbox_size_m), [np.eye(4), *info.symmetries_discrete]


def _posed(points: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Points (Q, P, 3) of Q models (or (P, 3), shared) moved by their poses T (Q, 4, 4); returns (Q, P, 3)."""
    return points @ T[:, :3, :3].transpose(0, 2, 1) + T[:, None, :3, 3]


@dataclass(frozen=True)
class _KeyTable:
    """Key points of the models seen by one grouping run, padded to common sizes so any objects' key points
    stack into one array."""

    row: dict[int, int]  # obj_id → row of the arrays
    points: np.ndarray  # (M, P, 3) model-frame key points [m]; short sets repeat their last point
    sym_points: np.ndarray  # (M, S, P, 3) the key points moved by each symmetry to try (S index 0: identity)
    sym_valid: np.ndarray  # (M, S) bool, False on padding symmetries
    point_valid: np.ndarray  # (M, P) bool, False on padding points


def _key_table(models: ModelSet, obj_ids: set[int]) -> _KeyTable:
    """The padded key points and symmetry-moved key points of the models `obj_ids`, computed once."""
    ids = sorted(obj_ids)
    kps = [_key_points(models.info[o]) for o in ids]
    n_p = max((len(p) for p, _ in kps), default=1)
    n_s = max((len(s) for _, s in kps), default=1)
    points = np.zeros((len(ids), n_p, 3))
    sym_points = np.zeros((len(ids), n_s, n_p, 3))
    sym_valid = np.zeros((len(ids), n_s), bool)
    for m, (pts, syms) in enumerate(kps):
        # A repeated point leaves every max distance unchanged.
        points[m] = pts[np.minimum(np.arange(n_p), len(pts) - 1)]
        sym_points[m, :len(syms)] = _posed(points[m], np.stack(syms))
        sym_valid[m, :len(syms)] = True
    point_valid = np.arange(n_p) < np.array([len(p) for p, _ in kps], int).reshape(-1, 1)
    return _KeyTable({o: m for m, o in enumerate(ids)}, points, sym_points, sym_valid, point_valid)


def _deviations(T_ref_from_inst: np.ndarray, T_ref_from_obj: np.ndarray, rows: np.ndarray, keys: _KeyTable
                ) -> tuple[np.ndarray, np.ndarray]:
    """Max key-point distance [m] between Q pairs of poses of one model each, minimised over its symmetries.

    T_ref_from_inst (A, Q, 4, 4): the instance poses under A registrations; T_ref_from_obj (Q, 4, 4): the
    layout's poses; rows (Q,): the pair's model row in `keys`. Returns the deviations (A, Q) and the
    index (A, Q) of the symmetry achieving each.
    """
    R_t = T_ref_from_inst[:, :, None, :3, :3].transpose(0, 1, 2, 4, 3)  # (A, Q, 1, 3, 3)
    pa = keys.sym_points[rows] @ R_t + T_ref_from_inst[:, :, None, None, :3, 3]  # (A, Q, S, P, 3)
    diff = pa - _posed(keys.points[rows], T_ref_from_obj)[:, None]
    sq = np.einsum("...i,...i->...", diff, diff).max(-1)  # (A, Q, S); sqrt is monotone, so taken after max
    # Compared as distances, not squares: the loop's ties between symmetries, exactly.
    dev = np.sqrt(np.where(keys.sym_valid[rows], sq, np.inf))
    return dev.min(-1), dev.argmin(-1)


def _kabsch(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Rigid T (4, 4) minimising ||T·src − dst|| over point pairs (N, 3)."""
    cs, cd = src.mean(0), dst.mean(0)
    U, _, Vt = np.linalg.svd((src - cs).T @ (dst - cd))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return make_T(R, cd - R @ cs)


@dataclass
class _Group:
    """A layout being built: objects posed in the reference camera frame, member frames registered to it."""

    objects: list[tuple[int, int, np.ndarray]]  # (obj_id, gt_idx where first seen, T_ref_from_model)
    members: list[tuple[Frame, np.ndarray, dict[int, int]]] = field(default_factory=list)
    max_dev_m: float = 0.0


def _poses(Ts: list[np.ndarray]) -> np.ndarray:
    """Stack 4x4 transforms into (N, 4, 4), also for N = 0."""
    return np.array(Ts, float).reshape(-1, 4, 4)


def _register(g: _Group, obj_ids: np.ndarray, gt_idx: list[int], T_cam_from_inst: np.ndarray, keys: _KeyTable,
              cfg: LayoutConfig) -> tuple[np.ndarray, dict[int, int], float] | None:
    """T_ref_from_cam, {layout object index: gt_idx} and max deviation [m] when the frame fits the layout.

    The frame's N instances: obj_ids (N,), gt_idx (N), T_cam_from_inst (N, 4, 4) [m]. Each instance paired
    with a layout object of its model is an anchor registration; under each, the instances take in turn
    the free layout object of their model that deviates least, and the anchor holds when all agree.
    """
    g_ids = np.array([o[0] for o in g.objects], int)
    same = obj_ids[:, None] == g_ids[None, :]  # (N, J)
    aj, ai = np.nonzero(same.T)  # anchors, layout-object-major as the layout lists them
    if not len(aj):
        return None
    T_ref_from_obj = _poses([o[2] for o in g.objects])
    pi, pj = np.nonzero(same)  # (instance, layout object) pairs of one model, instance-major
    H = T_ref_from_obj[aj] @ invert_T(T_cam_from_inst[ai])  # (A, 4, 4) T_ref_from_cam of each anchor
    rows = np.array([keys.row[o] for o in g_ids[pj]], int)
    dev, sym = _deviations(H[:, None] @ T_cam_from_inst[pi], T_ref_from_obj[pj], rows, keys)
    cands: dict[int, list[tuple[int, int]]] = {}  # per instance: its (pair, layout object), j ascending
    for q, (i, j) in enumerate(zip(pi.tolist(), pj.tolist(), strict=True)):
        cands.setdefault(i, []).append((q, j))
    need = min(cfg.min_common, len(g.objects), len(gt_idx))
    best = None
    for a, d in enumerate(dev.tolist()):
        pairs, n_common = _assign(d, list(cands.values()), cfg.tol_m)
        # Every shared object must agree, else something moved.
        if len(pairs) < n_common or len(pairs) < need:
            continue
        worst = max(d[q] for q in pairs)
        if best is None or len(pairs) > len(best[1]) or (len(pairs) == len(best[1]) and worst < best[2]):
            best = (a, pairs, worst)
    if best is None:
        return None
    a, pairs, worst = best
    r, valid = rows[pairs], keys.point_valid[rows[pairs]]
    # Matched key points pair after pair, the instance's (symmetry-moved) ones registered by the anchor and
    # taken back to the camera: the loop's exact Kabsch input (a near-degenerate one amplifies any rounding).
    pa = _posed(keys.sym_points[r, sym[a, pairs]], H[a] @ T_cam_from_inst[pi[pairs]])[valid]
    src = transform_points(invert_T(H[a]), pa)
    dst = _posed(keys.points[r], T_ref_from_obj[pj[pairs]])[valid]
    match = {int(pj[q]): gt_idx[pi[q]] for q in pairs}
    return _kabsch(src, dst), match, worst


def _assign(dev: list[float], cands: list[list[tuple[int, int]]], tol_m: float) -> tuple[list[int], int]:
    """Greedy matching under one registration: each instance in turn takes the free candidate that deviates
    least (the first on ties) and keeps it when within tol_m [m].

    dev: deviation [m] per (instance, layout object) pair; cands: per instance, its (pair, layout object).
    Returns the kept pairs in instance order and how many instances had a free candidate.
    """
    used: set[int] = set()
    pairs, n_common = [], 0
    for cs in cands:
        pick = None
        for c in cs:
            if c[1] not in used and (pick is None or dev[c[0]] < dev[pick[0]]):
                pick = c
        if pick is None:
            continue
        n_common += 1
        if dev[pick[0]] <= tol_m:
            used.add(pick[1])
            pairs.append(pick[0])
    return pairs, n_common


def _group_frames(frames: list[Frame], models: ModelSet, cfg: LayoutConfig) -> list[_Group]:
    """Frames grouped into static layouts, in frame order: each joins the best-registering layout or starts one."""
    modelled = {o: has_model(models, o) for o in {i.obj_id for fr in frames for i in fr.instances}}
    keys = _key_table(models, {o for o, ok in modelled.items() if ok})
    groups: list[_Group] = []
    for fr in frames:
        insts = [i for i in fr.instances if modelled[i.obj_id]]
        obj_ids = np.array([i.obj_id for i in insts], int)
        gt_idx = [i.gt_idx for i in insts]
        T_ci = _poses([i.T_cam_from_model for i in insts])
        fits = [(g, r) for g in groups if (r := _register(g, obj_ids, gt_idx, T_ci, keys, cfg)) is not None]
        if fits:
            g, (T_rc, match, dev) = max(fits, key=lambda x: (len(x[1][1]), -x[1][2]))
            matched_gt = set(match.values())
            for inst in insts:
                if inst.gt_idx not in matched_gt:
                    match[len(g.objects)] = inst.gt_idx
                    g.objects.append((inst.obj_id, inst.gt_idx, T_rc @ inst.T_cam_from_model))
            g.members.append((fr, T_rc, match))
            g.max_dev_m = max(g.max_dev_m, dev)
        else:
            g = _Group([(i.obj_id, i.gt_idx, i.T_cam_from_model) for i in insts])
            g.members.append((fr, np.eye(4), {k: i.gt_idx for k, i in enumerate(insts)}))
            groups.append(g)
    return groups


def _spread(items: list, k: int) -> list:
    if len(items) <= k:
        return items
    return [items[int(i)] for i in np.linspace(0, len(items) - 1, k).round()]


def _world_of_group(g: _Group, models: ModelSet, cfg: LayoutConfig
                    ) -> tuple[np.ndarray, WorldEstimate | None, np.ndarray | None, list[int], str | None]:
    """T_world_from_ref, the estimate (None when given), the fused cloud in the reference frame, depth im_ids,
    and why the depth fit failed (None: it did not, or was not tried)."""
    ref = g.members[0][0]
    if cfg.use_given_world and ref.camera.T_cam_from_world is not None:
        return T_world_from_cam(ref.camera), None, None, [], None
    depth_members = _spread([m for m in g.members if m[0].has_depth], cfg.max_depth_frames)
    pts_all, uv_all, ids_all = [], [], []
    for v, (fr, T_rc, match) in enumerate(depth_members):
        depth = fr.depth_m()
        _, vis = frame_masks(fr, models, depth)
        idimg = np.zeros(depth.shape, np.int64)
        gt_to_k = {gi: k for k, gi in enumerate(i.gt_idx for i in fr.instances)}
        for oi, gi in match.items():
            idimg[vis[gt_to_k[gi]] & (idimg == 0)] = oi + 1
        pts, uv = depth_points(depth, fr.camera.K, max_depth_m=cfg.plane.max_depth_m)
        ids_all.append(idimg[uv[:, 1], uv[:, 0]])
        pts_all.append(transform_points(T_rc, pts))
        uv_all.append(uv + np.array([v * (fr.camera.width + 4096), 0]))
    cloud = np.concatenate(pts_all) if pts_all else None
    depth_ids = [m[0].im_id for m in depth_members]
    failed = None
    if cloud is not None:
        try:
            block = max(16, max(ref.camera.width, ref.camera.height) // 24)
            est = world_from_cloud(cloud, np.concatenate(uv_all), np.concatenate(ids_all), cfg.seed, cfg.plane, block)
            return est.T_world_from_cam, est, cloud, depth_ids, None
        except FrameSkipped as e:
            failed = e.message
    est = world_from_models([o[2] for o in g.objects], [models.get(o[0]) for o in g.objects], cfg.seed)
    return est.T_world_from_cam, est, cloud, depth_ids, failed


def _usable_frames(ds: BopDataset, split: str, scene_id: int, frames: list[int] | None,
                   skipped: list[FrameSkipped] | None, check_images: bool = False, sensor: str | None = None
                   ) -> tuple[list[Frame], dict[int, list[int]]]:
    """Frames with at least one GT instance that has a model, and the model-less object ids per frame.

    A malformed scene file raises InputError; a frame whose own entries (or, with check_images, image
    files) are malformed is appended to `skipped` with the error line as its reason (raised without it).
    """
    sc = ds.scene(split, scene_id, sensor)
    sc.load()
    models = ds.models
    ids = sc.im_ids if frames is None else [i for i in sc.im_ids if i in set(frames)]
    usable, missing = [], {}
    for im in ids:
        try:
            fr = sc.frame(im)
            if check_images:
                fr.check()
        except InputError as e:
            if skipped is None:
                raise
            skipped.append(FrameSkipped(e.line(), frame_key(ds.name, split, sc.sensor, scene_id, im), scene_id, im))
            continue
        lost = sorted({i.obj_id for i in fr.instances if not has_model(models, i.obj_id)})
        if lost:
            missing[im] = lost
        if not any(has_model(models, i.obj_id) for i in fr.instances):
            if skipped is not None:
                skipped.append(FrameSkipped("no GT instance with an object model", fr.key, fr.scene_id, fr.im_id))
            continue
        usable.append(fr)
    return usable, missing


def scene_frame_groups(ds: BopDataset, split: str, scene_id: int, cfg: LayoutConfig | None = None,
                       frames: list[int] | None = None, skipped: list[FrameSkipped] | None = None,
                       sensor: str | None = None) -> list[list[int]]:
    """The static layouts of a scene as lists of image ids, from the GT poses alone (cheap: no depth read).

    `scene_layouts(..., frames=group, sensor=sensor)` on one of these groups gives exactly that one layout,
    so the groups are the work units of `generate`. sensor: a multi-sensor scene's `{sensor}` suffix
    (None: the classic files, or the first sensor when the scene has only suffixed ones).
    """
    usable, _ = _usable_frames(ds, split, scene_id, frames, skipped, sensor=sensor)
    return [[fr.im_id for fr, _, _ in g.members] for g in _group_frames(usable, ds.models, cfg or LayoutConfig())]


def scene_layouts(ds: BopDataset, split: str, scene_id: int, cfg: LayoutConfig | None = None,
                  frames: list[int] | None = None, skipped: list[FrameSkipped] | None = None,
                  sensor: str | None = None) -> list[Layout]:
    """The static layouts of one BOP scene (optionally only the frames `frames`; of one sensor's frames,
    as in `scene_frame_groups`), each with its world frame.

    Frames without any GT instance that has a model, with malformed entries or image files (`Frame.check`),
    or that cannot get a world frame, are appended to `skipped` (when given) as FrameSkipped naming the
    frame and the reason; a malformed scene file raises InputError.
    """
    cfg = cfg or LayoutConfig()
    models = ds.models
    usable, missing = _usable_frames(ds, split, scene_id, frames, skipped, check_images=True, sensor=sensor)
    # A sensor's layouts are its own (registered within its frames), keyed like its frames (`test_cam1`).
    sc = ds.scene(split, scene_id, sensor)
    out = []
    for g in _group_frames(usable, models, cfg):
        try:
            T_wr, est, cloud, depth_ids, depth_failed = _world_of_group(g, models, cfg)
        except FrameSkipped as e:
            if skipped is not None:
                skipped.extend(FrameSkipped(e.message, fr.key, fr.scene_id, fr.im_id) for fr, _, _ in g.members)
            continue
        objects = [SceneObject(oid, gi, T_wr @ T, models.get(oid)) for oid, gi, T in g.objects]
        views = []
        for fr, T_rc, match in g.members:
            T_wc = T_world_from_cam(fr.camera) if est is None else T_wr @ T_rc
            views.append(View(fr.im_id, fr.camera.K, fr.camera.width, fr.camera.height, T_wc, dict(match), fr))
        pts_w = None if cloud is None else fuse_views([(cloud, T_wr)], cfg.voxel_m)
        # Named by its first frame, so a layout computed alone (one work unit) has the same key.
        key = f"{ds.name}/{with_sensor(split, sc.sensor)}/{scene_id:06d}/layout_{views[0].im_id:06d}"
        out.append(Layout(key, objects, views, pts_w, "given" if est is None else est.source, est, depth_ids,
                          depth_failed, g.max_dev_m,
                          {v.im_id: missing[v.im_id] for v in views if v.im_id in missing}))
    return out
