"""The object model every stage after `world` shares: a Layout of posed objects in a z-up world frame.

A Layout is a set of frames in which the objects keep their relative poses (one static arrangement):
grasps, paths and relations are computed once per layout in the world frame and projected into each
of its views. The world frame is SPEC's: z up from the support plane, origin on it, x along the
dominant table edge, metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bopask.geometry import invert_T, project, transform_points
from bopask.io.bop import Frame
from bopask.io.models import ObjectModel
from bopask.world.plane import WorldEstimate


@dataclass
class SceneObject:
    """One physical object of a layout.

    For BOP data `model` is the mesh and `T_world_from_model` its pose; for a capture there is no mesh,
    `T_world_from_model` is the identity and the object is only its observed cloud.
    """

    obj_id: int
    gt_idx: int  # index in the reference view's scene_gt (capture: 0)
    T_world_from_model: np.ndarray  # (4, 4) [m]
    model: ObjectModel | None = None
    points_world: np.ndarray | None = None  # (N, 3) [m] surface samples or observed points
    normals_world: np.ndarray | None = None  # (N, 3) unit outward normals
    label: str | None = None  # free-text description (capture labels.json)

    @property
    def key(self) -> tuple[int, int]:
        """(obj_id, gt_idx): names the object among twins of the same model."""
        return (self.obj_id, self.gt_idx)

    def vertices_world(self) -> np.ndarray:
        """Mesh vertices (V, 3) [m] in the world, or the observed points when there is no mesh."""
        if self.model is not None:
            return transform_points(self.T_world_from_model, self.model.vertices_m)
        assert self.points_world is not None, "an object needs a mesh or points"
        return self.points_world

    def aabb_world(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned box (lo (3,), hi (3,)) [m] of the object in the world frame."""
        v = self.vertices_world()
        return v.min(0), v.max(0)

    def center_world(self) -> np.ndarray:
        """Centre (3,) [m]: of the world AABB for a mesh; for an observed cloud, the area centroid of its filled
        footprint on the table (x, y) at the AABB's mid-height (a cloud's box is skewed by the faces the camera
        sees, its points by their density)."""
        lo, hi = self.aabb_world()
        if self.model is not None:
            return (lo + hi) / 2
        return np.array([*footprint_centroid(self.points_world[:, :2]), (lo[2] + hi[2]) / 2])


FOOTPRINT_CELL_M = 0.005
FOOTPRINT_CLOSE_CELLS = 3  # bridges the gaps between voxelised (6 mm) samples and small holes in the depth


def footprint_centroid(xy: np.ndarray, cell_m: float = FOOTPRINT_CELL_M) -> np.ndarray:
    """Area centroid (2,) [m] of the footprint of points xy (N, 2) [m]: their cells on a grid of cell_m,
    closed and hole-filled."""
    from scipy import ndimage

    pad = FOOTPRINT_CLOSE_CELLS + 1
    lo = xy.min(0)
    ij = np.floor((xy - lo) / cell_m).astype(np.int64) + pad
    occ = np.zeros(ij.max(0) + pad + 1, bool)
    occ[ij[:, 0], ij[:, 1]] = True
    st = ndimage.generate_binary_structure(2, 2)
    occ = ndimage.binary_fill_holes(ndimage.binary_closing(occ, st, iterations=FOOTPRINT_CLOSE_CELLS))
    return lo + (np.argwhere(occ).mean(0) - pad + 0.5) * cell_m


@dataclass
class View:
    """One image of a layout: camera intrinsics, its world pose, and which scene_gt entry is which object."""

    im_id: int
    K: np.ndarray  # (3, 3)
    width: int
    height: int
    T_world_from_cam: np.ndarray  # (4, 4) [m]
    gt_idx_of: dict[int, int]  # object index in Layout.objects → gt_idx in this frame's scene_gt
    frame: Frame | None = None

    @property
    def T_cam_from_world(self) -> np.ndarray:
        """The inverse (4, 4) [m] of T_world_from_cam."""
        return invert_T(self.T_world_from_cam)

    def project_world(self, points_world: np.ndarray) -> np.ndarray:
        """Pixels uv_px (N, 2) of world points (N, 3); NaN behind the camera."""
        return project(transform_points(self.T_cam_from_world, points_world), self.K)


@dataclass(frozen=True)
class CaptureInputs:
    """What a capture layout was made from (`bopask.world.capture.capture_layout`); ids are instance ids."""

    name: str  # the capture folder's name
    depth_path: Path
    mask_source: str  # "file" (mask.png) or "segmented"
    instance_mask: np.ndarray  # (H, W) int: the instance id of each pixel, 0 for none
    objects_without_depth: list[int]  # left out: too few valid depth points
    object_depth: dict[int, dict[str, float]]  # depth_coverage, core_coverage, kept_fraction (0–1) per instance
    unreliable_depth: dict[int, str]  # kept but not grasped on: why its depth is not to be trusted
    depth_m: np.ndarray | None = None  # (H, W) [m] the capture's depth (0: missing), for what the camera saw through


@dataclass
class Layout:
    """A static arrangement of objects seen from one or more views."""

    key: str  # e.g. "lmo/test/000002/layout_000"
    objects: list[SceneObject]
    views: list[View]
    scene_points_world: np.ndarray | None = None  # (M, 3) [m] fused depth cloud (table and objects), if any
    world_source: str = "given"  # "given" (cam_R_w2c), "depth" (RANSAC plane), "models" (depth-free)
    world_fit: WorldEstimate | None = None  # the estimated world frame (None: the dataset's own)
    depth_frames: list[int] = field(default_factory=list)  # im_ids whose depth the world frame was fitted to
    depth_failed: str | None = None  # why the depth fit failed, when the posed models gave the frame instead
    max_registration_dev_m: float = 0.0  # largest deviation of an object pose between the views [m]
    missing_models: dict[int, list[int]] = field(default_factory=dict)  # im_id → obj_ids without a model file
    capture: CaptureInputs | None = None  # a capture's inputs (None for BOP layouts)

    @property
    def frames(self) -> list[int]:
        """The views' im_ids."""
        return [v.im_id for v in self.views]

    def object_index(self, obj_id: int, gt_idx: int) -> int:
        """Index in `objects` of the object with this key; KeyError listing the keys when there is none."""
        for i, o in enumerate(self.objects):
            if o.key == (obj_id, gt_idx):
                return i
        raise KeyError(f"no object ({obj_id}, {gt_idx}) in layout {self.key}; have {[o.key for o in self.objects]}")
