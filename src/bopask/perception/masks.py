"""Instance masks from any source: BOP mask files, renders of the posed models, an instance-id image,
or a user's own instance segmenter behind the `Segmenter` protocol.

Masks are (N, H, W) bool in scene_gt order (BOP) or in instance-id order (captures, segmenters).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from bopask.geometry import transform_points
from bopask.io.bop import Frame
from bopask.io.models import ModelSet
from bopask.render import render_instance, visible_mask

# SmartShopper keeps Mask R-CNN detections at a confidence of at least 0.5.
MIN_SCORE = 0.5


def has_model(models: ModelSet, obj_id: int) -> bool:
    """Whether obj_id has both a models_info entry and a mesh file (releases sometimes lack some PLYs)."""
    return obj_id in models and models.path(obj_id).is_file()


def rendered_depths(frame: Frame, models: ModelSet) -> np.ndarray:
    """Depth (N, H, W) float32 [m] of each GT instance rendered alone (0 off the model or without a model)."""
    W, H = frame.camera.width, frame.camera.height
    out = np.zeros((len(frame.instances), H, W), np.float32)
    for k, inst in enumerate(frame.instances):
        if has_model(models, inst.obj_id):
            m = models.get(inst.obj_id)
            out[k] = render_instance(transform_points(inst.T_cam_from_model, m.vertices_m), m.faces,
                                     frame.camera.K, W, H).depth_m
    return out


def frame_masks(frame: Frame, models: ModelSet, depth_m: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Full and visible masks (N, H, W) bool of a frame's GT instances, in scene_gt order.

    Mask files are used where present. Otherwise full = the rendered silhouette; visible = bop19's test
    (rendered depth not behind the scene depth by more than 15 mm) against `depth_m` (H, W) [m] (or the
    frame's depth file), and without depth against the z-buffer of all the posed models (the minimum of
    their rendered depths). Instances with neither a mask file nor a model get empty masks.
    """
    N, W, H = len(frame.instances), frame.camera.width, frame.camera.height
    full = np.zeros((N, H, W), bool)
    vis = np.zeros((N, H, W), bool)
    have_full = [frame.mask(i.gt_idx, visible=False) for i in frame.instances]
    have_vis = [frame.mask(i.gt_idx, visible=True) for i in frame.instances]
    depths = None
    if any(f is None for f in have_full) or any(v is None for v in have_vis):
        depths = rendered_depths(frame, models)
    if depth_m is None and frame.has_depth and any(v is None for v in have_vis):
        depth_m = frame.depth_m()
    if depth_m is None and depths is not None:
        zbuf = np.where(depths > 0, depths, np.inf).min(0)
        depth_m = np.where(np.isfinite(zbuf), zbuf, 0).astype(np.float32)
    for k in range(N):
        full[k] = have_full[k] if have_full[k] is not None else depths[k] > 0
        if have_vis[k] is not None:
            vis[k] = have_vis[k]
        else:
            vis[k] = visible_mask(depths[k], depth_m)
    return full, vis


def instance_masks(instance_mask: np.ndarray) -> tuple[list[int], np.ndarray]:
    """An instance-id image (H, W) int (0 = none) → its ids (sorted) and their masks (N, H, W) bool."""
    ids = [int(i) for i in np.unique(instance_mask) if i != 0]
    return ids, np.stack([instance_mask == i for i in ids]) if ids else np.zeros((0, *instance_mask.shape), bool)


def instance_image(segments: list[tuple[np.ndarray, float, str]], shape: tuple[int, int],
                   min_score: float = MIN_SCORE) -> tuple[np.ndarray, dict[int, str]]:
    """A segmenter's output → instance-id image (H, W) int32 (ids 1.. by descending score; a pixel claimed
    twice goes to the higher score) and their labels {id: label}. Detections below min_score are dropped.
    """
    kept = sorted((s for s in segments if s[1] >= min_score), key=lambda s: -s[1])
    img = np.zeros(shape, np.int32)
    labels: dict[int, str] = {}
    for i, (mask, _, label) in enumerate(kept, start=1):
        img[(img == 0) & mask.astype(bool)] = i
        labels[i] = label
    return img, labels


class Segmenter(Protocol):
    """A user's instance segmenter: RGB (H, W, 3) uint8 → [(mask (H, W) bool, score 0–1, label)]."""

    def __call__(self, rgb: np.ndarray) -> list[tuple[np.ndarray, float, str]]: ...
