"""Grasps on the objects of a Layout: candidates per object, collisions with neighbours, the best few.

BOP objects are sampled on their mesh in the model frame, once per (model, gripper, config), and the
cached grasps are posed for every instance; capture objects are sampled on their observed cloud plus
a single-view completion of the hidden side (`single_view`). World frame z-up, table at z = 0, metres.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from functools import partial

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from bopask.geometry import invert_T, transform_points
from bopask.grasp.cache import PROCESS_CACHE, GraspCache
from bopask.grasp.collision import box_hits, crop_near, gripper_reach_m, lowest_z
from bopask.grasp.gripper import FRANKA_HAND, Gripper, gripper_boxes
from bopask.grasp.nms import nms, suppressed
from bopask.grasp.sampler import GraspSet, SamplerParams, edge_flags, sample_grasps
from bopask.grasp.single_view import ObjectCloud, complete_object, outside_outline, seen_behind, seen_empty
from bopask.grasp.types import Grasp
from bopask.io.models import ObjectModel
from bopask.plan.shadow import shadow_points
from bopask.scene import Layout, SceneObject

OWN_POINTS_M = 0.005  # scene-cloud points this close to the grasped object's own points are that object
SHADOW_STEP_M = 0.006  # spacing of the samples standing for a neighbour's unseen space


@dataclass(frozen=True)
class GraspConfig(SamplerParams):
    """Grasp selection: the sampler's settings plus sampling density, NMS, preferences, output size."""

    top_k: int = 5
    nms_distance_m: float = 0.03
    nms_angle_deg: float = 30.0
    n_points: int = 2000  # surface samples of a mesh for pairing
    n_collision_points: int = 5000  # denser surface samples of a mesh for collision tests
    table_clearance_m: float = 0.002  # lowest gripper point at least this above the table
    collision_tol_m: float = 0.001  # mesh tests may report boxes this close to a neighbour as hits
    prefer_above: float = 0.3  # score weight of approaching downwards
    prefer_camera: float = 0.2  # score weight of approaching along the camera's line of sight
    prefer_balanced: float = 0.2  # score weight of a short lever of the object's weight about the closing axis
    balance_lever_m: float = 0.1  # a lever this long or longer scores 1 − prefer_balanced
    shadow_m: float = 0.15  # a mesh-less neighbour occupies its camera shadow up to this far (horizontally) behind it
    seed: int = 0

    def sampler_params(self) -> SamplerParams:
        return SamplerParams(**{f.name: getattr(self, f.name) for f in fields(SamplerParams)})


NORMAL_RADIUS_M = 0.006  # mesh normals are averaged over this radius: scanned facets are noisy, box corners sharp
CHECK_RADIUS_M = 0.003  # ... and over this one too: contacts must pass the cone test with both (edges disagree)
EDGE_RADIUS_M = 0.004  # a sample is at an edge when a facet this close turns more than EDGE_ANGLE_DEG away
EDGE_ANGLE_DEG = 45.0


def _surface(obj: SceneObject, n: int, seed: int, cache: GraspCache
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Surface samples (n, 3) [m, model frame] with unit normals averaged over NORMAL_RADIUS_M and over
    CHECK_RADIUS_M of surface (n, 3) each, and edge flags (n,) bool (facets facing the opposite way, the
    far side of a thin wall, count in neither). Cached per model."""
    assert obj.model is not None

    def compute() -> tuple[np.ndarray, ...]:
        mesh = obj.model.mesh
        p, face = trimesh.sample.sample_surface(mesh, n, seed=seed)
        dense, dface = trimesh.sample.sample_surface(mesh, 8 * n, seed=seed + 1)
        dist, idx = cKDTree(dense).query(p, k=64, distance_upper_bound=NORMAL_RADIUS_M)
        fn = np.asarray(mesh.face_normals)
        # Facets facing away from the sample's own are the far side of a thin wall (a bowl's), not its surface.
        same_side = np.einsum("nki,ni->nk", fn[dface[np.where(np.isfinite(dist), idx, 0)]], fn[face]) > -0.5
        out = []
        for radius in (NORMAL_RADIUS_M, CHECK_RADIUS_M):
            w = (dist <= radius) & same_side
            nrm = (fn[dface[np.where(w, idx, 0)]] * w[..., None]).sum(1) + fn[face]
            out.append(nrm / np.linalg.norm(nrm, axis=1, keepdims=True))
        dots = np.einsum("nki,ni->nk", fn[dface[np.where(np.isfinite(dist), idx, 0)]], out[0])
        turned = (dist <= EDGE_RADIUS_M) & (dots > -0.5) & (dots < np.cos(np.deg2rad(EDGE_ANGLE_DEG)))
        return (np.asarray(p), out[0], out[1], turned.any(1))

    return cache.model_arrays(obj.model, ("grasp_surface", n, seed), compute)


def model_surface_samples(obj: SceneObject, n: int, seed: int, cache: GraspCache | None = None
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Surface samples (n, 3) [m] of a mesh in its model frame and unit normals (n, 3): face normals
    averaged over NORMAL_RADIUS_M of surface (exact on flat faces, smoothed on scanned ones). Cached per model."""
    p, nrm, _, _ = _surface(obj, n, seed, PROCESS_CACHE if cache is None else cache)
    return p, nrm


def _viewpoint(layout: Layout) -> np.ndarray | None:
    """Camera centre (3,) [m] of the layout's first view, if any."""
    return layout.views[0].T_world_from_cam[:3, 3] if layout.views else None


def _trusted_depth(layout: Layout, obj: SceneObject) -> np.ndarray:
    """The capture's depth (H, W) [m] with a capture object's mask border (the mask grown by 2 px, less its core
    eroded by `border_px`) given its core's nearest pixel's depth: border pixels mix the object with what is
    behind it, so a hidden point is checked against the object's own trusted surface there."""
    from scipy import ndimage

    from bopask.perception.cloud import border_px, flying_pixels, valid_depth

    depth = layout.capture.depth_m
    if obj.points_world is None or len(obj.points_world) == 0:
        return depth
    view = layout.views[0]
    mask = layout.capture.instance_mask == obj.obj_id
    z = float(np.median(transform_points(view.T_cam_from_world, obj.points_world)[:, 2]))
    core = ndimage.binary_erosion(mask, iterations=border_px(z, float(view.K[0, 0]), np.inf))
    core &= valid_depth(depth) & ~flying_pixels(depth)
    if not core.any():
        return depth
    band = ndimage.binary_dilation(mask, iterations=2) & ~core
    _, (iv, iu) = ndimage.distance_transform_edt(~core, return_indices=True)
    out = depth.copy()
    out[band] = depth[iv[band], iu[band]]
    return out


def _capture_cloud(layout: Layout, obj: SceneObject, cache: GraspCache) -> ObjectCloud:
    """Observed + completed cloud of a mesh-less object, cached per layout and object key."""
    clouds = cache.layout(layout).clouds
    if obj.key not in clouds:
        vp = _viewpoint(layout)
        if vp is None:
            vp = obj.points_world.mean(0) + [0, 0, 1.0]  # no view: assume a camera above
        carve = behind = outside = None
        if layout.views and layout.capture is not None and layout.capture.depth_m is not None:
            view = layout.views[0]
            depth, K, T_cw = layout.capture.depth_m, view.K, view.T_cam_from_world
            carve = partial(seen_empty, depth_m=_trusted_depth(layout, obj), K=K, T_cam_from_world=T_cw)
            behind = partial(seen_behind, depth_m=depth, K=K, T_cam_from_world=T_cw)
            if layout.capture.instance_mask is not None:
                outside = partial(outside_outline, mask=layout.capture.instance_mask == obj.obj_id, depth_m=depth, K=K,
                                  T_cam_from_world=T_cw)
        clouds[obj.key] = complete_object(obj.points_world, vp, seen_empty_fn=carve, seen_behind_fn=behind,
                                          outside_fn=outside)
    return clouds[obj.key]


def collision_points_world(layout: Layout, obj_index: int, cfg: GraspConfig, cache: GraspCache | None = None
                           ) -> np.ndarray:
    """Points (M, 3) [m, world] standing for object obj_index in collision tests (mesh samples or the
    completed cloud)."""
    cache = PROCESS_CACHE if cache is None else cache
    obj = layout.objects[obj_index]
    if obj.model is not None:
        p, _ = model_surface_samples(obj, cfg.n_collision_points, cfg.seed, cache)
        return transform_points(obj.T_world_from_model, p)
    return _capture_cloud(layout, obj, cache).points


def _local_grasps(layout: Layout, obj: SceneObject, gripper: Gripper, cfg: GraspConfig, cache: GraspCache
                  ) -> GraspSet:
    """Grasps in the world frame before table, preference, NMS and neighbour tests."""
    params = cfg.sampler_params()
    if obj.model is not None:
        def compute() -> tuple[np.ndarray, ...]:
            p, n, n_check, edge = _surface(obj, cfg.n_points, cfg.seed, cache)
            gs = sample_grasps(p, n, gripper, params, np.random.default_rng([cfg.seed, obj.obj_id]),
                               pair_points=~edge, check_normals=n_check, edge_points=edge)
            return tuple(getattr(gs, f.name) for f in fields(GraspSet))

        arrays = cache.model_arrays(obj.model, ("grasp_set", gripper, params, cfg.n_points, cfg.seed), compute)
        return GraspSet(*arrays).transformed(obj.T_world_from_model)
    cloud = _capture_cloud(layout, obj, cache)
    if len(cloud.points) < 10:
        return GraspSet(np.zeros((0, 4, 4)), np.zeros(0), np.zeros((0, 2, 3)), np.zeros((0, 2, 3)), np.zeros(0))
    edge = edge_flags(cloud.points, cloud.normals, EDGE_RADIUS_M, EDGE_ANGLE_DEG)
    supported = np.ones(len(cloud.points), bool) if cloud.supported is None else cloud.supported
    gs = sample_grasps(cloud.points, cloud.normals, gripper, params, np.random.default_rng([cfg.seed, obj.obj_id]),
                       pair_points=~edge & supported, edge_points=edge, floor_z_m=cfg.table_clearance_m)
    # A finger closing on a guessed wall that no measurement pins down may close on nothing.
    near = cKDTree(cloud.points).query(gs.contacts.reshape(-1, 3))[1].reshape(-1, 2) if len(gs) else np.zeros((0, 2), int)
    return gs.take(np.flatnonzero(supported[near].all(1)))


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


def centre_of_mass_world(layout: Layout, obj_index: int, cache: GraspCache) -> np.ndarray:
    """Centre of mass (3,) [m, world] of object obj_index at uniform density (as the simulator weighs it):
    of its mesh (its hull's when the mesh is not closed), or of its completed cloud."""
    obj = layout.objects[obj_index]
    if obj.model is None:
        return _capture_cloud(layout, obj, cache).points.mean(0)
    mesh = obj.model.mesh
    c = mesh.center_mass if mesh.is_watertight else mesh.convex_hull.center_mass
    return transform_points(obj.T_world_from_model, np.asarray(c, float)[None])[0]


def balance_preference(T_world_from_grasp: np.ndarray, centre_world: np.ndarray, cfg: GraspConfig) -> np.ndarray:
    """Score factor (G,) in [1 − cfg.prefer_balanced, 1]: lifted, the object's weight at centre_world (3,) [m]
    turns it about the closing axis x with the lever |((c − o) × ẑ) · x| [m]; the fingers resist that torque
    by friction over their small pads only (a drill held far from its centre swings down), so a short
    lever is preferred."""
    r = np.asarray(centre_world, float) - T_world_from_grasp[:, :3, 3]
    lever = np.abs(np.einsum("gi,gi->g", np.cross(r, [0.0, 0.0, 1.0]), T_world_from_grasp[:, :3, 0]))
    return 1 - cfg.prefer_balanced * np.clip(lever / cfg.balance_lever_m, 0, 1)


def _to_grasps(gs: GraspSet, score: np.ndarray) -> list[Grasp]:
    return [Grasp(gs.T_frame_from_grasp[i], float(gs.width_m[i]), float(score[i]), gs.contacts[i])
            for i in range(len(gs))]


def _cached(layout: Layout, obj_index: int, what: str, gripper: Gripper, cfg: GraspConfig, make, cache: GraspCache):
    """Cached per layout, object, pose, gripper and config (grasps and blockers of a layout share it)."""
    obj = layout.objects[obj_index]
    key = (what, obj.key, np.asarray(obj.T_world_from_model).tobytes(), gripper, replace(cfg, top_k=0))
    sets = cache.layout(layout).sets
    if key not in sets:
        sets[key] = make()
    return sets[key]


def scored_set(layout: Layout, obj_index: int, gripper: Gripper = FRANKA_HAND, cfg: GraspConfig | None = None,
               cache: GraspCache | None = None) -> tuple[GraspSet, np.ndarray]:
    """All table-collision-free grasps on object obj_index (world) and their final scores (G,), best
    first, before NMS and before any test against the other objects."""
    cfg = cfg or GraspConfig()
    cache = PROCESS_CACHE if cache is None else cache

    def make() -> tuple[GraspSet, np.ndarray]:
        gs = _local_grasps(layout, layout.objects[obj_index], gripper, cfg, cache)
        if len(gs) == 0:
            return gs, np.zeros(0)
        free = lowest_z(gs.T_frame_from_grasp, gripper.opening_m(gs.width_m), gripper) >= cfg.table_clearance_m
        gs = gs.take(np.flatnonzero(free))
        score = (gs.score * approach_preference(gs.T_frame_from_grasp, _viewpoint(layout), cfg)
                 * balance_preference(gs.T_frame_from_grasp, centre_of_mass_world(layout, obj_index, cache), cfg))
        order = np.argsort(-score, kind="stable")
        return gs.take(order), score[order]

    return _cached(layout, obj_index, "scored", gripper, cfg, make, cache)


def candidate_set(layout: Layout, obj_index: int, gripper: Gripper = FRANKA_HAND, cfg: GraspConfig | None = None,
                  cache: GraspCache | None = None) -> tuple[GraspSet, np.ndarray]:
    """`grasp_candidates` as arrays: the GraspSet (world) and final scores (G,), best first."""
    cfg = cfg or GraspConfig()
    cache = PROCESS_CACHE if cache is None else cache

    def make() -> tuple[GraspSet, np.ndarray]:
        gs, score = scored_set(layout, obj_index, gripper, cfg, cache)
        keep = nms(gs.T_frame_from_grasp, score, cfg.nms_distance_m, cfg.nms_angle_deg)
        return gs.take(keep), score[keep]

    return _cached(layout, obj_index, "nms", gripper, cfg, make, cache)


def grasp_candidates(layout: Layout, obj_index: int, gripper: Gripper = FRANKA_HAND,
                     cfg: GraspConfig | None = None, cache: GraspCache | None = None) -> list[Grasp]:
    """Scored, force-closure, NMS'ed, table-collision-free grasps on object obj_index, best first,
    before any test against the other objects."""
    gs, score = candidate_set(layout, obj_index, gripper, cfg, cache)
    return _to_grasps(gs, score)


def _cloud_tree(layout: Layout, obj: SceneObject, cache: GraspCache) -> tuple[np.ndarray, cKDTree | None]:
    """A mesh-less object's collision points (M, 3) [m, world] and their KD-tree, cached per layout."""
    trees = cache.layout(layout).cloud_trees
    if obj.key not in trees:
        pts = _capture_cloud(layout, obj, cache).points
        trees[obj.key] = (pts, cKDTree(pts) if len(pts) else None)
    return trees[obj.key]


def _obstacle_tree(layout: Layout, obj: SceneObject, cfg: GraspConfig, cache: GraspCache
                   ) -> tuple[np.ndarray, cKDTree | None]:
    """A mesh-less neighbour as an obstacle: its completed cloud, plus, when part of that is a guess no
    measurement pins down, the camera's shadow behind its measured points (to the table, or as far
    horizontally as the completed object is wide, at most cfg.shadow_m: its unseen back may be anywhere
    there), (M, 3) [m, world] and their KD-tree, cached per layout."""
    trees = cache.layout(layout).obstacle_trees
    if obj.key not in trees:
        cloud = _capture_cloud(layout, obj, cache)
        pts = cloud.points
        vp = _viewpoint(layout)
        # A prism's or a mirror's hidden back is a guess, measured support or not; a fitted axis needs no shadow.
        guessed = cloud.primitive in ("prism", "mirror") or (cloud.supported is not None and not cloud.supported.all())
        if guessed and vp is not None and obj.points_world is not None and len(obj.points_world):
            extent = min(float(np.ptp(pts[:, :2], axis=0).max()), cfg.shadow_m) if len(pts) else cfg.shadow_m
            shadow = shadow_points(obj.points_world, vp, extent, SHADOW_STEP_M)
            pts = np.concatenate([pts, shadow[shadow[:, 2] > cfg.table_clearance_m]])
        trees[obj.key] = (pts, cKDTree(pts) if len(pts) else None)
    return trees[obj.key]


def _object_radius(layout: Layout, j: int, cache: GraspCache) -> tuple[np.ndarray, float]:
    """Centre (3,) [m, world] and radius [m] of a ball holding object j."""
    obj = layout.objects[j]
    if obj.model is not None:
        lo, hi = obj.model.vertices_m.min(0), obj.model.vertices_m.max(0)
        return transform_points(obj.T_world_from_model, ((lo + hi) / 2)[None])[0], float(np.linalg.norm(hi - lo) / 2)
    pts = _cloud_tree(layout, obj, cache)[0]
    if len(pts) == 0:
        return np.zeros(3), -np.inf
    c = (pts.min(0) + pts.max(0)) / 2
    return c, float(np.linalg.norm(pts - c, axis=1).max())


def _hits_per_object(layout: Layout, obj_index: int, T: np.ndarray, width_m: np.ndarray, gripper: Gripper,
                     cfg: GraspConfig, cache: GraspCache) -> np.ndarray:
    """(G, n_objects) bool: which other objects each grasp's gripper boxes (fingers open, palm, corridor)
    meet. Meshes are tested exactly (`MeshCollider`, to 1 mm), mesh-less objects by their points."""
    out = np.zeros((len(T), len(layout.objects)), bool)
    if len(T) == 0:
        return out
    opening = gripper.opening_m(width_m)
    c_box, h_box = gripper_boxes(opening, gripper)  # (G, 4, 3) in the grasp frames
    reach = gripper_reach_m(gripper)
    for j in range(len(layout.objects)):
        if j == obj_index:
            continue
        centre, radius = _object_radius(layout, j, cache)
        near = np.flatnonzero(np.linalg.norm(T[:, :3, 3] - centre, axis=1) <= reach + radius)
        if len(near) == 0:
            continue
        obj = layout.objects[j]
        if obj.model is None:
            pts, tree = _obstacle_tree(layout, obj, cfg, cache)
            if tree is not None:
                local = crop_near(pts, T[near], gripper, tree)
                out[near, j] = box_hits(T[near], opening[near], local, gripper).any(1)
            continue
        T_mg = invert_T(obj.T_world_from_model) @ T[near]  # (n, 4, 4) model from grasp
        R = np.repeat(T_mg[:, None, :3, :3], c_box.shape[1], axis=1)  # (n, 4, 3, 3)
        centres = np.einsum("nij,nbj->nbi", T_mg[:, :3, :3], c_box[near]) + T_mg[:, None, :3, 3]
        hit = cache.collider(obj.model).boxes_hit(R.reshape(-1, 3, 3), centres.reshape(-1, 3), h_box[near].reshape(-1, 3),
                                       cfg.collision_tol_m)
        out[near, j] = hit.reshape(len(near), -1).any(1)
    return out


def colliding_objects(layout: Layout, obj_index: int, grasp: Grasp, gripper: Gripper = FRANKA_HAND,
                      cfg: GraspConfig | None = None, cache: GraspCache | None = None) -> list[int]:
    """Indices into layout.objects of the other objects that the gripper (fingers, palm, approach
    corridor) intersects when it executes `grasp` on object obj_index."""
    return colliding_objects_batch(layout, obj_index, [grasp], gripper, cfg, cache)[0]


def colliding_objects_batch(layout: Layout, obj_index: int, grasps: list[Grasp], gripper: Gripper = FRANKA_HAND,
                            cfg: GraspConfig | None = None, cache: GraspCache | None = None) -> list[list[int]]:
    """`colliding_objects` for many grasps at once: per grasp, the sorted indices of the other objects hit."""
    if not grasps:
        return []
    T = np.stack([g.T_world_from_grasp for g in grasps])
    w = np.array([g.width_m for g in grasps])
    hits = _hits_per_object(layout, obj_index, T, w, gripper, cfg or GraspConfig(),
                            PROCESS_CACHE if cache is None else cache)
    return [[int(j) for j in np.flatnonzero(row)] for row in hits]


def _scene_cloud_hits(layout: Layout, obj_index: int, T: np.ndarray, width_m: np.ndarray, gripper: Gripper,
                      cfg: GraspConfig, cache: GraspCache) -> np.ndarray:
    """(G,) bool: the gripper meets the measured scene cloud (the grasped object and the table excluded)."""
    if layout.scene_points_world is None or len(T) == 0:
        return np.zeros(len(T), bool)
    memo = cache.layout(layout)
    if memo.scene_tree is None:
        memo.scene_tree = cKDTree(layout.scene_points_world)
    pts = crop_near(layout.scene_points_world, T, gripper, memo.scene_tree)
    pts = pts[pts[:, 2] > cfg.table_clearance_m + 0.003]  # the table is the plane z = 0, tested exactly
    obj = layout.objects[obj_index]
    if len(pts) and obj.model is not None:
        own = cache.collider(obj.model)
        local = transform_points(invert_T(obj.T_world_from_model), pts)
        pts = pts[(own.distance(local) > OWN_POINTS_M) & ~own.inside(local)]
    elif len(pts):
        tree = _cloud_tree(layout, obj, cache)[1]
        if tree is not None:
            pts = pts[tree.query(pts)[0] > OWN_POINTS_M]
        band = _silhouette_band(layout, obj, cache)
        if band is not None and len(pts):
            uv = np.round(layout.views[0].project_world(pts))
            H, W = band.shape
            inside = np.all(np.isfinite(uv), axis=1) & (uv[:, 0] >= 0) & (uv[:, 0] < W) & (uv[:, 1] >= 0) & (uv[:, 1] < H)
            own = np.zeros(len(pts), bool)
            own[inside] = band[uv[inside, 1].astype(int), uv[inside, 0].astype(int)]
            pts = pts[~own]
    return box_hits(T, gripper.opening_m(width_m), pts, gripper).any(1)


def _silhouette_band(layout: Layout, obj: SceneObject, cache: GraspCache) -> np.ndarray | None:
    """(H, W) bool: a capture object's mask grown by twice the border its robust cloud drops (`border_px`
    at its range): there real depth mixes the object with what lies behind it (masks a few pixels off, depth
    smoothed across the edge), so scene points there are the object's smeared edge, not an obstacle. None
    without a capture's instance mask. Cached per layout."""
    from scipy import ndimage

    from bopask.perception.cloud import border_px

    if layout.capture is None or not layout.views or obj.points_world is None or len(obj.points_world) == 0:
        return None
    bands = cache.layout(layout).silhouette_bands
    if obj.key not in bands:
        view = layout.views[0]
        z = float(np.median(transform_points(view.T_cam_from_world, obj.points_world)[:, 2]))
        r = 2 * border_px(z, float(view.K[0, 0]), np.inf)
        bands[obj.key] = ndimage.binary_dilation(layout.capture.instance_mask == obj.obj_id, iterations=r)
    return bands[obj.key]


def unreliable_depth(layout: Layout, obj_index: int) -> str | None:
    """Why a capture object's depth cannot be grasped on (`CaptureInputs.unreliable_depth`), or None."""
    obj = layout.objects[obj_index]
    if obj.model is not None or layout.capture is None:
        return None
    return layout.capture.unreliable_depth.get(obj.obj_id)


def narrowest_width_m(xy: np.ndarray, step_deg: float = 2.0) -> float:
    """The narrowest width [m] of planar points xy (N, 2) [m]: the least span of their projections on the
    directions every step_deg over half a turn (a caliper; 2° leaves under 0.02% of error on a box)."""
    if len(xy) < 2:
        return 0.0
    a = np.deg2rad(np.arange(0.0, 180.0, step_deg))
    proj = xy @ np.stack([np.cos(a), np.sin(a)])
    return float(np.ptp(proj, axis=0).min())


def no_grasp_reason(layout: Layout, obj_index: int, gripper: Gripper = FRANKA_HAND, cfg: GraspConfig | None = None,
                    cache: GraspCache | None = None) -> str:
    """Why object obj_index has no grasp: its depth is unreliable, it is too wide, no antipodal pair fits,
    every candidate meets the table, or all collide with the scene (checked in that order)."""
    cfg = cfg or GraspConfig()
    cache = PROCESS_CACHE if cache is None else cache
    why = unreliable_depth(layout, obj_index)
    if why:
        return why
    obj = layout.objects[obj_index]
    if obj.model is None:
        pts = _capture_cloud(layout, obj, cache).points
        if len(pts) < 10:
            return f"too little depth: {len(pts)} points"
        w = narrowest_width_m(pts[:, :2])
        if w > gripper.max_width_m and len(_local_grasps(layout, obj, gripper, cfg, cache)) == 0:
            return f"too wide for the gripper: {w:.2f} m at its narrowest"
    if len(_local_grasps(layout, obj, gripper, cfg, cache)) == 0:
        return "no antipodal contact pair fits the gripper"
    if len(scored_set(layout, obj_index, gripper, cfg, cache)[0]) == 0:
        return "every candidate meets the table"
    return "all candidates collide"


def object_grasps(layout: Layout, obj_index: int, gripper: Gripper = FRANKA_HAND, cfg: GraspConfig | None = None,
                  cache: GraspCache | None = None) -> list[Grasp]:
    """The best cfg.top_k grasps on object obj_index that collide with nothing (other objects, the table,
    the scene cloud), NMS'ed among themselves: a colliding grasp suppresses no free one. Best first;
    deterministic for cfg.seed. None for an object whose depth is unreliable (`unreliable_depth`). `cache`:
    where derived data is kept (default: the process's, in memory)."""
    cfg = cfg or GraspConfig()
    cache = PROCESS_CACHE if cache is None else cache
    if unreliable_depth(layout, obj_index):
        return []
    gs, score = scored_set(layout, obj_index, gripper, cfg, cache)
    T_all = gs.T_frame_from_grasp
    keep: list[int] = []
    start, chunk = 0, max(16, 4 * cfg.top_k)
    while start < len(gs) and len(keep) < cfg.top_k:  # best first, in growing chunks: most objects stop early
        idx = np.arange(start, min(len(gs), start + chunk))
        idx = idx[~suppressed(T_all[keep], T_all[idx], cfg.nms_distance_m, cfg.nms_angle_deg)]
        T, w = T_all[idx], gs.width_m[idx]
        bad = _hits_per_object(layout, obj_index, T, w, gripper, cfg, cache).any(1) | _scene_cloud_hits(
            layout, obj_index, T, w, gripper, cfg, cache)
        for k in idx[~bad]:
            if len(keep) < cfg.top_k and not suppressed(T_all[keep], T_all[k:k + 1], cfg.nms_distance_m,
                                                        cfg.nms_angle_deg)[0]:
                keep.append(int(k))
        start, chunk = start + chunk, 2 * chunk
    keep_arr = np.asarray(keep, np.int64)
    return _to_grasps(gs.take(keep_arr), score[keep_arr])


__all__ = ["GraspConfig", "balance_preference", "centre_of_mass_world", "grasp_candidates", "no_grasp_reason", "unreliable_depth", "narrowest_width_m", "colliding_objects", "colliding_objects_batch", "object_grasps",
           "candidate_set", "scored_set", "approach_preference", "collision_points_world"]


def warm_model_grasps(model: ObjectModel, cache: GraspCache, gripper: Gripper = FRANKA_HAND,
                      cfg: GraspConfig | None = None) -> None:
    """Compute (or load) a model's model-frame grasp candidates (and the surface samples they come from) into
    `cache`, so that every layout, instance and (through its folder) worker process reuses them."""
    cfg = cfg or GraspConfig()
    obj = SceneObject(model.obj_id, 0, np.eye(4), model)
    _local_grasps(Layout("warm", [obj], []), obj, gripper, cfg, cache)
