"""A capture folder (one RGB-D view, SPEC) → a one-view Layout in its estimated world frame.

Objects come from the capture's instance mask (obj_id = instance id, gt_idx 0, identity pose, no mesh), or,
without mask.png, from the table-top segmentation (`world.unmasked`): their observed points, with normals
facing the camera: of a mask.png, `robust_object_cloud` (mask border and flying pixels dropped, the support
plane removed, the mask core's 3D patch, outliers, 6 mm voxels); of a segmented mask, cut from the depth
itself, `object_cloud` (flying pixels, voxels, outliers). An object whose mask interior mostly
lacks depth (transparent, black or shiny surfaces) is kept, flagged in the layout's capture.unreliable_depth (instance
id → reason): its cloud is not the object's, so it gets no grasps.
"""

from __future__ import annotations

import numpy as np

from bopask.errors import FrameSkipped, InputError
from bopask.geometry import transform_directions, transform_points
from bopask.io.capture import Capture
from bopask.io.labels import object_name
from bopask.perception.appearance import describe_objects
from bopask.perception.cloud import (
    VOXEL_M,
    depth_to_cloud,
    estimate_normals,
    object_cloud,
    robust_object_cloud,
    voxel_down,
)
from bopask.perception.masks import instance_masks
from bopask.scene import CaptureInputs, Layout, SceneObject, View
from bopask.world.plane import PlaneConfig, WorldEstimate, world_from_depth
from bopask.world.unmasked import with_instances

MIN_OBJECT_POINTS = 10
# A sensor seeing an opaque surface returns depth on nearly all of its interior (ClearGrasp's painted
# copies: 95%); transparent, black or shiny ones leave a quarter or more of it empty.
MIN_CORE_COVERAGE = 0.85
MIN_KEPT_FRACTION = 0.2  # of the mask's pixels: fewer kept means the mask's depth is mostly missing or the table


def support_plane_cam(T_world_from_cam: np.ndarray) -> np.ndarray:
    """The table z = 0 as (4,) [n, d] in the camera frame: n·p + d = the height [m] above it of p (camera)."""
    return np.asarray(T_world_from_cam, float)[2].copy()


def depth_verdict(cloud) -> str | None:
    """Why an object's cloud (`RobustCloud`) cannot be trusted for grasping, or None."""
    if cloud.core_coverage < MIN_CORE_COVERAGE:
        return (f"unreliable depth: {100 * cloud.core_coverage:.0f}% of its mask's interior has depth "
                "(transparent, black or shiny?)")
    if cloud.kept_fraction < MIN_KEPT_FRACTION:
        return f"too little depth: {100 * cloud.kept_fraction:.0f}% of its mask"
    return None


def capture_world(capture: Capture, seed: int = 0, cfg: PlaneConfig | None = None) -> WorldEstimate:
    """The world frame of a capture: its support plane, with the instance mask (mask.png, else the segmented
    one) as object pixels.

    Raises InputError naming the depth file when no support plane is found (a capture has one view only).
    """
    capture = with_instances(capture, seed)
    try:
        return world_from_depth(capture.depth_m, capture.K, object_mask=capture.instance_mask, seed=seed, cfg=cfg)
    except FrameSkipped as e:
        raise InputError(e.message, capture.depth_path or capture.path) from None


def _describe_unlabelled(capture: Capture, objects: list[SceneObject]) -> None:
    """Label each object without a labels.json entry by what the image shows: size class, colour name, and its
    side where that is shared."""
    todo = [o for o in objects if not o.label]
    if not todo:
        return
    masks = [capture.instance_mask == o.obj_id for o in todo]
    for o, text in zip(todo, describe_objects(capture.rgb, masks, [o.points_world for o in todo]), strict=True):
        o.label = text


def capture_layout(capture: Capture, seed: int = 0, cfg: PlaneConfig | None = None) -> Layout:
    """One-view Layout of a capture; without a mask.png its objects are segmented (none found: no objects,
    but a world frame all the same). Its `capture` (CaptureInputs) holds the mask used and whence, and
    what each object's depth was like.

    Raises InputError when no support plane is found, or when mask.png is given but none of its
    instances has MIN_OBJECT_POINTS valid depth points.
    """
    capture = with_instances(capture, seed)
    est = capture_world(capture, seed, cfg)
    T_wc = est.T_world_from_cam
    objects, gt_idx_of = [], {}
    ids, masks = instance_masks(capture.instance_mask) if capture.instance_mask is not None else ([], [])
    skipped, depth_info, unreliable = [], {}, {}
    plane = support_plane_cam(T_wc)
    # labels.json names mask.png's ids; a placeholder ("not named", "object 3") is described like no label.
    labels = {i: object_name(t) for i, t in capture.labels.items()} if capture.mask_source == "file" else {}
    for iid, m in zip(ids, masks, strict=True):
        cloud = robust_object_cloud(capture.depth_m, capture.K, m, plane, VOXEL_M)
        # A segmented mask is cut from this depth (above the plane, at its jumps): no border to distrust.
        pts = cloud.points_cam if capture.mask_source == "file" else object_cloud(capture.depth_m, capture.K, m,
                                                                                  VOXEL_M)
        depth_info[iid] = {"depth_coverage": round(cloud.depth_coverage, 4), "core_coverage":
                           round(cloud.core_coverage, 4), "kept_fraction": round(cloud.kept_fraction, 4)}
        why = depth_verdict(cloud)
        if len(pts) < MIN_OBJECT_POINTS:
            skipped.append(iid)
            continue
        if why:
            unreliable[iid] = why
        nrm = estimate_normals(pts, k=20, radius=0.03)
        gt_idx_of[len(objects)] = 0
        objects.append(SceneObject(iid, 0, np.eye(4), None, transform_points(T_wc, pts),
                                   transform_directions(T_wc, nrm), labels.get(iid)))
    _describe_unlabelled(capture, objects)
    if capture.mask_source == "file" and not objects:
        what = f"no instance among {skipped} has {MIN_OBJECT_POINTS} valid depth points" if skipped else \
            "holds no instance id (all 0)"
        raise InputError(what, capture.path / "mask.png")
    scene_cam = voxel_down(depth_to_cloud(capture.depth_m, capture.K)[0], VOXEL_M)
    view = View(0, capture.K, capture.width, capture.height, T_wc, gt_idx_of, None)
    inputs = CaptureInputs(capture.path.resolve().name, capture.depth_path, capture.mask_source,
                           capture.instance_mask, skipped, depth_info, unreliable, capture.depth_m)
    return Layout(f"capture/{capture.path.name}", objects, [view], transform_points(T_wc, scene_cam),
                  est.source, world_fit=est, capture=inputs)
