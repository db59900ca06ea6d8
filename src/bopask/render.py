"""Ray-cast rendering of posed meshes: model depth, full and visible masks, as bop_toolkit computes them.

Open3D's RaycastingScene casts one ray per pixel centre. Full silhouettes are cast over each model's
projected box, which may extend beyond the image, so `bbox_obj` and `px_count_all` count the part
outside the image as bop_toolkit's enlarged render does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from bopask.geometry import project

# bop_toolkit's tolerance for calling a model pixel visible against the scene depth (calc_gt_info.py).
VISIB_DELTA_M = 0.015


@dataclass
class InstanceRender:
    """One posed model rendered alone."""

    depth_m: np.ndarray  # (H, W) float32, 0 off the model, inside the image
    px_count_all: int  # silhouette pixels, including outside the image
    bbox_obj: tuple[int, int, int, int]  # [x, y, w, h] of the silhouette, may leave the image; -1s if none


def _tensor_mesh(vertices: np.ndarray, faces: np.ndarray) -> o3d.t.geometry.TriangleMesh:
    m = o3d.t.geometry.TriangleMesh()
    m.vertex.positions = o3d.core.Tensor(np.ascontiguousarray(vertices, np.float32))
    m.triangle.indices = o3d.core.Tensor(np.ascontiguousarray(faces, np.int32))
    return m


def _cast(scene: o3d.t.geometry.RaycastingScene, K: np.ndarray, u: np.ndarray, v: np.ndarray) -> dict:
    """Cast rays from the camera centre through pixel centres (u, v) (N,); t_hit is depth z [m]."""
    d = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u, dtype=float)], 1)
    rays = np.concatenate([np.zeros_like(d), d], 1).astype(np.float32)
    return scene.cast_rays(o3d.core.Tensor(rays))


def box_2d(uv: np.ndarray) -> tuple[int, int, int, int]:
    """bop_toolkit's calc_2d_bbox of pixel coordinates (N, 2): [x_min, y_min, x_max−x_min, y_max−y_min]."""
    if len(uv) == 0:
        return (-1, -1, -1, -1)
    lo, hi = uv.min(0), uv.max(0)
    return (int(lo[0]), int(lo[1]), int(hi[0] - lo[0]), int(hi[1] - lo[1]))


def render_instance(vertices_cam: np.ndarray, faces: np.ndarray, K: np.ndarray, width: int, height: int,
                    max_extent_px: int = 4096) -> InstanceRender:
    """Render one mesh given in the camera frame (V, 3) [m], faces (F, 3)."""
    depth = np.zeros((height, width), np.float32)
    front = vertices_cam[:, 2] > 1e-4
    if not np.any(front):
        return InstanceRender(depth, 0, (-1, -1, -1, -1))
    uv = project(vertices_cam[front], K)
    lo = np.floor(uv.min(0)).astype(int) - 1
    hi = np.ceil(uv.max(0)).astype(int) + 1
    # Only the image plus a margin: a model crossing z = 0 would project to infinity.
    lo = np.maximum(lo, [-max_extent_px, -max_extent_px])
    hi = np.minimum(hi, [width + max_extent_px, height + max_extent_px])
    if np.any(hi < lo):
        return InstanceRender(depth, 0, (-1, -1, -1, -1))
    us, vs = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1))
    us, vs = us.ravel(), vs.ravel()
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(_tensor_mesh(vertices_cam, faces))
    t = _cast(scene, K, us.astype(float), vs.astype(float))["t_hit"].numpy()
    hit = np.isfinite(t)
    inside = hit & (us >= 0) & (us < width) & (vs >= 0) & (vs < height)
    depth[vs[inside], us[inside]] = t[inside]
    bbox = box_2d(np.stack([us[hit], vs[hit]], 1))
    return InstanceRender(depth, int(hit.sum()), bbox)


@dataclass
class SceneRender:
    """All posed models of a frame rendered together."""

    depth_m: np.ndarray  # (H, W) float32 z-buffer of the models, 0 = background
    instance_id: np.ndarray  # (H, W) int32: index of the front-most model, −1 = background
    normals_cam: np.ndarray  # (H, W, 3) float32 unit normals of the hit triangles, facing the camera
    primitive_id: np.ndarray | None = None  # (H, W) int64: hit triangle's index in its mesh, −1 = background


def render_scene(meshes_cam: list[tuple[np.ndarray, np.ndarray]], K: np.ndarray, width: int,
                 height: int) -> SceneRender:
    """Z-buffer of several meshes [(vertices_cam (V, 3) [m], faces (F, 3))] at every pixel centre."""
    scene = o3d.t.geometry.RaycastingScene()
    gid_to_index = {}
    for i, (v, f) in enumerate(meshes_cam):
        gid_to_index[scene.add_triangles(_tensor_mesh(v, f))] = i
    vs, us = np.mgrid[0:height, 0:width]
    r = _cast(scene, K, us.ravel().astype(float), vs.ravel().astype(float))
    t = r["t_hit"].numpy().reshape(height, width)
    gid = r["geometry_ids"].numpy().reshape(height, width).astype(np.int64)
    n = r["primitive_normals"].numpy().reshape(height, width, 3)
    hit = np.isfinite(t)
    lut = np.full(max(gid_to_index, default=0) + 2, -1, np.int32)
    for g, i in gid_to_index.items():
        lut[g] = i
    inst = np.where(hit, lut[np.where(hit, gid, -1)], -1).astype(np.int32)
    # Orient normals towards the camera (rays go +z through the pixel).
    rays = np.stack([(us - K[0, 2]) / K[0, 0], (vs - K[1, 2]) / K[1, 1], np.ones_like(us, float)], -1)
    flip = np.sum(n * rays, -1) > 0
    n[flip] *= -1
    n[~hit] = 0
    prim = np.where(hit, r["primitive_ids"].numpy().reshape(height, width).astype(np.int64), -1)
    return SceneRender(np.where(hit, t, 0).astype(np.float32), inst, n.astype(np.float32), prim)


def occluded(meshes: list[tuple[np.ndarray, np.ndarray]], origins: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """(N,) bool: whether rays from origins (N, 3) [m] along directions (N, 3) hit any of the meshes
    [(vertices (V, 3) [m], faces (F, 3))], all in one frame (shadow rays, line-of-sight tests)."""
    scene = o3d.t.geometry.RaycastingScene()
    for v, f in meshes:
        scene.add_triangles(_tensor_mesh(v, f))
    rays = np.concatenate([origins, directions], 1).astype(np.float32)
    return np.isfinite(scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy())


def visible_mask(model_depth_m: np.ndarray, scene_depth_m: np.ndarray, delta_m: float = VISIB_DELTA_M) -> np.ndarray:
    """bop_toolkit 'bop19' visibility: model pixels not occluded by the scene depth by more than delta.

    Pixels where the scene depth is missing (0) count as visible, as bop19 does.
    """
    on = model_depth_m > 0
    missing = scene_depth_m <= 0
    return on & (missing | (model_depth_m - scene_depth_m <= delta_m))
