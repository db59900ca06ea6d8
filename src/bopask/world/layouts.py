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


def _deviation(T_a: np.ndarray, T_b: np.ndarray, info: ModelInfo) -> tuple[float, np.ndarray, np.ndarray]:
    """Max key-point distance [m] between two poses of one model, minimised over its symmetries, with the
    matched key points (P, 3) of each pose."""
    pts, syms = _key_points(info)
    pb = transform_points(T_b, pts)
    best = None
    for S in syms:
        pa = transform_points(T_a @ S, pts)
        dev = float(np.max(np.linalg.norm(pa - pb, axis=1)))
        if best is None or dev < best[0]:
            best = (dev, pa, pb)
    return best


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


def _register(g: _Group, insts: list, models: ModelSet, cfg: LayoutConfig
              ) -> tuple[np.ndarray, dict[int, int], float] | None:
    """T_ref_from_cam, {layout object index: gt_idx} and max deviation when the frame fits the layout."""
    best = None
    for oid, _, T_ro in g.objects:
        for inst in insts:
            if inst.obj_id != oid:
                continue
            H = T_ro @ invert_T(inst.T_cam_from_model)
            match, used, src, dst, devs = {}, set(), [], [], []
            n_common = 0
            for inst2 in insts:
                cands = [j for j, o in enumerate(g.objects) if o[0] == inst2.obj_id and j not in used]
                if not cands:
                    continue
                n_common += 1
                scored = [(_deviation(H @ inst2.T_cam_from_model, g.objects[j][2], models.info[inst2.obj_id]), j)
                          for j in cands]
                (dev, pa, pb), j = min(scored, key=lambda s: s[0][0])
                if dev <= cfg.tol_m:
                    match[j] = inst2.gt_idx
                    used.add(j)
                    src.append(transform_points(invert_T(H), pa))
                    dst.append(pb)
                    devs.append(dev)
            # Every shared object must agree, else something moved.
            if len(match) < n_common or len(match) < min(cfg.min_common, len(g.objects), len(insts)):
                continue
            if best is None or len(match) > len(best[1]) or (len(match) == len(best[1]) and max(devs) < best[2]):
                best = (_kabsch(np.concatenate(src), np.concatenate(dst)), match, max(devs))
    return best


def _group_frames(frames: list[Frame], models: ModelSet, cfg: LayoutConfig) -> list[_Group]:
    groups: list[_Group] = []
    for fr in frames:
        insts = [i for i in fr.instances if has_model(models, i.obj_id)]
        fits = [(g, r) for g in groups if (r := _register(g, insts, models, cfg)) is not None]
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
                    ) -> tuple[np.ndarray, WorldEstimate | None, np.ndarray | None, list[int], dict]:
    """T_world_from_ref, the estimate (None when given), the fused cloud in the reference frame, depth im_ids."""
    ref = g.members[0][0]
    meta: dict = {}
    if cfg.use_given_world and ref.camera.T_cam_from_world is not None:
        return T_world_from_cam(ref.camera), None, None, [], meta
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
    if cloud is not None:
        try:
            block = max(16, max(ref.camera.width, ref.camera.height) // 24)
            est = world_from_cloud(cloud, np.concatenate(uv_all), np.concatenate(ids_all), cfg.seed, cfg.plane, block)
            return est.T_world_from_cam, est, cloud, depth_ids, meta
        except FrameSkipped as e:
            meta["depth_failed"] = e.message
    est = world_from_models([o[2] for o in g.objects], [models.get(o[0]) for o in g.objects], cfg.seed)
    return est.T_world_from_cam, est, cloud, depth_ids, meta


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
            skipped.append(FrameSkipped(e.line(), frame_key(ds.name, split, sc.sensor, scene_id, im)))
            continue
        lost = sorted({i.obj_id for i in fr.instances if not has_model(models, i.obj_id)})
        if lost:
            missing[im] = lost
        if not any(has_model(models, i.obj_id) for i in fr.instances):
            if skipped is not None:
                skipped.append(FrameSkipped("no GT instance with an object model", fr.key))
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
            T_wr, est, cloud, depth_ids, meta = _world_of_group(g, models, cfg)
        except FrameSkipped as e:
            if skipped is not None:
                skipped.extend(FrameSkipped(e.message, fr.key) for fr, _, _ in g.members)
            continue
        objects = [SceneObject(oid, gi, T_wr @ T, models.get(oid)) for oid, gi, T in g.objects]
        views = []
        for fr, T_rc, match in g.members:
            T_wc = T_world_from_cam(fr.camera) if est is None else T_wr @ T_rc
            views.append(View(fr.im_id, fr.camera.K, fr.camera.width, fr.camera.height, T_wc, dict(match), fr))
        pts_w = None if cloud is None else fuse_views([(cloud, T_wr)], cfg.voxel_m)
        meta |= {"frames": [v.im_id for v in views], "depth_frames": depth_ids,
                 "max_registration_dev_m": g.max_dev_m,
                 "missing_models": {v.im_id: missing[v.im_id] for v in views if v.im_id in missing}}
        if est is not None:
            meta |= {"residual_m": est.residual_m, "inliers": est.inliers, "camera_height_m": est.camera_height_m,
                     "world": {k: v for k, v in est.to_json().items() if k != "T_world_from_cam"}}
        # Named by its first frame, so a layout computed alone (one work unit) has the same key.
        key = f"{ds.name}/{with_sensor(split, sc.sensor)}/{scene_id:06d}/layout_{views[0].im_id:06d}"
        out.append(Layout(key, objects, views, pts_w, "given" if est is None else est.source, meta))
    return out
