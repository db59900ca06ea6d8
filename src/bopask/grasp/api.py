"""Grasps on the objects of a Layout: candidates per object, collisions with neighbours, the best few.

BOP objects are sampled on their mesh in the model frame, once per (model, gripper, config), and the
cached grasps are posed for every instance; capture objects are sampled on their observed cloud plus
a single-view completion of the hidden side (`single_view`). World frame z-up, table at z = 0, metres.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from bopask.geometry import transform_points
from bopask.grasp.collision import box_hits, crop_near, lowest_z
from bopask.grasp.gripper import FRANKA_HAND, Gripper
from bopask.grasp.nms import nms
from bopask.grasp.sampler import GraspSet, SamplerParams, sample_grasps
from bopask.grasp.single_view import complete_object
from bopask.grasp.types import Grasp
from bopask.scene import Layout, SceneObject

OWN_POINTS_M = 0.005  # scene-cloud points this close to the grasped object's own points are that object


@dataclass(frozen=True)
class GraspConfig(SamplerParams):
    """Grasp selection: the sampler's settings plus sampling density, NMS, preferences, output size."""

    top_k: int = 5
    nms_distance_m: float = 0.03
    nms_angle_deg: float = 30.0
    n_points: int = 2000  # surface samples of a mesh for pairing
    n_collision_points: int = 5000  # denser surface samples of a mesh for collision tests
    table_clearance_m: float = 0.002  # lowest gripper point at least this above the table
    prefer_above: float = 0.3  # score weight of approaching downwards
    prefer_camera: float = 0.2  # score weight of approaching along the camera's line of sight
    seed: int = 0

    def sampler_params(self) -> SamplerParams:
        return SamplerParams(**{f.name: getattr(self, f.name) for f in fields(SamplerParams)})


NORMAL_RADIUS_M = 0.006  # mesh normals are averaged over this radius: scanned facets are noisy, box corners sharp


def model_surface_samples(obj: SceneObject, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Surface samples (n, 3) [m] of a mesh in its model frame and unit normals (n, 3): face normals
    averaged over NORMAL_RADIUS_M of surface (exact on flat faces, smoothed on scanned ones). Cached on the model."""
    assert obj.model is not None
    key = ("grasp_surface", n, seed)
    if key not in obj.model._cache:
        mesh = obj.model.mesh
        p, face = trimesh.sample.sample_surface(mesh, n, seed=seed)
        dense, dface = trimesh.sample.sample_surface(mesh, 8 * n, seed=seed + 1)
        dist, idx = cKDTree(dense).query(p, k=64, distance_upper_bound=NORMAL_RADIUS_M)
        fn = np.asarray(mesh.face_normals)
        w = np.isfinite(dist)
        nb = fn[dface[np.where(w, idx, 0)]] * w[..., None]
        nrm = nb.sum(1) + fn[face]
        obj.model._cache[key] = (np.asarray(p), nrm / np.linalg.norm(nrm, axis=1, keepdims=True))
    return obj.model._cache[key]


def _viewpoint(layout: Layout) -> np.ndarray | None:
    """Camera centre (3,) [m] of the layout's first view, if any."""
    return layout.views[0].T_world_from_cam[:3, 3] if layout.views else None


def _capture_cloud(layout: Layout, obj: SceneObject):
    """Observed + completed cloud of a mesh-less object, cached in layout.meta per object key."""
    cache = layout.meta.setdefault("grasp_clouds", {})
    if obj.key not in cache:
        vp = _viewpoint(layout)
        if vp is None:
            vp = obj.points_world.mean(0) + [0, 0, 1.0]  # no view: assume a camera above
        cache[obj.key] = complete_object(obj.points_world, vp)
    return cache[obj.key]


def collision_points_world(layout: Layout, obj_index: int, cfg: GraspConfig) -> np.ndarray:
    """Points (M, 3) [m, world] standing for object obj_index in collision tests (mesh samples or the
    completed cloud)."""
    obj = layout.objects[obj_index]
    if obj.model is not None:
        p, _ = model_surface_samples(obj, cfg.n_collision_points, cfg.seed)
        return transform_points(obj.T_world_from_model, p)
    return _capture_cloud(layout, obj).points


def _local_grasps(layout: Layout, obj: SceneObject, gripper: Gripper, cfg: GraspConfig) -> GraspSet:
    """Grasps in the world frame before table, preference, NMS and neighbour tests."""
    params = cfg.sampler_params()
    if obj.model is not None:
        key = ("grasp_set", gripper, params, cfg.n_points, cfg.seed)
        if key not in obj.model._cache:
            p, n = model_surface_samples(obj, cfg.n_points, cfg.seed)
            obj.model._cache[key] = sample_grasps(p, n, gripper, params, np.random.default_rng([cfg.seed, obj.obj_id]))
        return obj.model._cache[key].transformed(obj.T_world_from_model)
    cloud = _capture_cloud(layout, obj)
    if len(cloud.points) < 10:
        return GraspSet(np.zeros((0, 4, 4)), np.zeros(0), np.zeros((0, 2, 3)), np.zeros((0, 2, 3)), np.zeros(0))
    return sample_grasps(cloud.points, cloud.normals, gripper, params, np.random.default_rng([cfg.seed, obj.obj_id]))


def approach_preference(T_world_from_grasp: np.ndarray, viewpoint: np.ndarray | None, cfg: GraspConfig
                        ) -> np.ndarray:
    """Score factor (G,) in [1 − weights, 1]: approaching downwards and along the camera's line of sight
    (from the camera's side, where the object was seen) are preferred."""
    a = T_world_from_grasp[:, :3, 2]
    f = 1 - cfg.prefer_above - cfg.prefer_camera + cfg.prefer_above * np.clip(-a[:, 2], 0, 1)
    if viewpoint is None:
        return f + cfg.prefer_camera
    v = T_world_from_grasp[:, :3, 3] - viewpoint
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return f + cfg.prefer_camera * np.clip(np.einsum("gi,gi->g", a, v), 0, 1)


def _to_grasps(gs: GraspSet, score: np.ndarray) -> list[Grasp]:
    return [Grasp(gs.T_frame_from_grasp[i], float(gs.width_m[i]), float(score[i]), gs.contacts[i])
            for i in range(len(gs))]


def candidate_set(layout: Layout, obj_index: int, gripper: Gripper = FRANKA_HAND, cfg: GraspConfig | None = None
                  ) -> tuple[GraspSet, np.ndarray]:
    """`grasp_candidates` as arrays: the GraspSet (world) and final scores (G,), best first."""
    cfg = cfg or GraspConfig()
    gs = _local_grasps(layout, layout.objects[obj_index], gripper, cfg)
    if len(gs) == 0:
        return gs, np.zeros(0)
    free = lowest_z(gs.T_frame_from_grasp, gripper.opening_m(gs.width_m), gripper) >= cfg.table_clearance_m
    gs = gs.take(np.flatnonzero(free))
    score = gs.score * approach_preference(gs.T_frame_from_grasp, _viewpoint(layout), cfg)
    keep = nms(gs.T_frame_from_grasp, score, cfg.nms_distance_m, cfg.nms_angle_deg)
    return gs.take(keep), score[keep]


def grasp_candidates(layout: Layout, obj_index: int, gripper: Gripper = FRANKA_HAND,
                     cfg: GraspConfig | None = None) -> list[Grasp]:
    """Scored, force-closure, NMS'ed, table-collision-free grasps on object obj_index, best first,
    before any test against the other objects."""
    gs, score = candidate_set(layout, obj_index, gripper, cfg)
    return _to_grasps(gs, score)


def _hits_per_object(layout: Layout, obj_index: int, T: np.ndarray, width_m: np.ndarray, gripper: Gripper,
                     cfg: GraspConfig) -> np.ndarray:
    """(G, n_objects) bool: which other objects each grasp's gripper intersects."""
    out = np.zeros((len(T), len(layout.objects)), bool)
    opening = gripper.opening_m(width_m)
    for j in range(len(layout.objects)):
        if j == obj_index:
            continue
        pts = crop_near(collision_points_world(layout, j, cfg), T, gripper)
        out[:, j] = box_hits(T, opening, pts, gripper).any(1)
    return out


def colliding_objects(layout: Layout, obj_index: int, grasp: Grasp, gripper: Gripper = FRANKA_HAND,
                      cfg: GraspConfig | None = None) -> list[int]:
    """Indices into layout.objects of the other objects that the gripper (fingers, palm, approach
    corridor) intersects when it executes `grasp` on object obj_index."""
    hits = _hits_per_object(layout, obj_index, grasp.T_world_from_grasp[None], np.array([grasp.width_m]),
                            gripper, cfg or GraspConfig())
    return [int(j) for j in np.flatnonzero(hits[0])]


def _scene_cloud_hits(layout: Layout, obj_index: int, T: np.ndarray, width_m: np.ndarray, gripper: Gripper,
                      cfg: GraspConfig) -> np.ndarray:
    """(G,) bool: the gripper meets the measured scene cloud (the grasped object and the table excluded)."""
    if layout.scene_points_world is None or len(T) == 0:
        return np.zeros(len(T), bool)
    pts = crop_near(layout.scene_points_world, T, gripper)
    pts = pts[pts[:, 2] > cfg.table_clearance_m + 0.003]  # the table is the plane z = 0, tested exactly
    own = collision_points_world(layout, obj_index, cfg)
    if len(pts) and len(own):
        pts = pts[cKDTree(own).query(pts)[0] > OWN_POINTS_M]
    return box_hits(T, gripper.opening_m(width_m), pts, gripper).any(1)


def object_grasps(layout: Layout, obj_index: int, gripper: Gripper = FRANKA_HAND, cfg: GraspConfig | None = None
                  ) -> list[Grasp]:
    """The best cfg.top_k grasps on object obj_index that collide with nothing: other objects, the table,
    the scene cloud. Best first; deterministic for cfg.seed."""
    cfg = cfg or GraspConfig()
    gs, score = candidate_set(layout, obj_index, gripper, cfg)
    T, w = gs.T_frame_from_grasp, gs.width_m
    bad = _hits_per_object(layout, obj_index, T, w, gripper, cfg).any(1) | _scene_cloud_hits(
        layout, obj_index, T, w, gripper, cfg)
    keep = np.flatnonzero(~bad)[:cfg.top_k]
    return _to_grasps(gs.take(keep), score[keep])


__all__ = ["GraspConfig", "grasp_candidates", "colliding_objects", "object_grasps", "candidate_set",
           "approach_preference", "collision_points_world"]
