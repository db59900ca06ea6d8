"""Colour of a rendered frame: Lambert + ambient shading of the hit faces' colours with cast shadows, a
wood-grain table, and a vertical gradient where rays miss everything."""

from __future__ import annotations

import numpy as np

from bopask.geometry import backproject, invert_T, transform_points
from bopask.render import SceneRender, occluded
from bopask.synth.catalogue import BACKGROUND_BOTTOM, BACKGROUND_TOP, TABLE_COLOR

AMBIENT = 0.35
DIFFUSE = 0.65
SHADOW_BIAS_M = 0.001  # shadow rays start this far towards the light, off the surface they leave


def _wood(points_world: np.ndarray) -> np.ndarray:
    """Brightness factor (N,) of a wood grain along world x at table points (N, 3) [m]."""
    x, y = points_world[..., 0], points_world[..., 1]
    grain = np.sin(140.0 * y + 1.5 * np.sin(6.0 * x) + 0.6 * np.sin(29.0 * x + 2.0 * y))
    return 0.9 + 0.06 * grain


def in_shadow(render: SceneRender, K: np.ndarray, meshes_cam: list[tuple[np.ndarray, np.ndarray]],
              light_cam: np.ndarray) -> np.ndarray:
    """(H, W) bool: rendered points whose ray towards the light (3,) (unit, camera frame) meets a mesh."""
    pts_cam, uv = backproject(render.depth_m, K)
    out = np.zeros(render.depth_m.shape, bool)
    dirs = np.broadcast_to(light_cam, pts_cam.shape)
    out[uv[:, 1], uv[:, 0]] = occluded(meshes_cam, pts_cam + SHADOW_BIAS_M * dirs, dirs)
    return out


def shade(render: SceneRender, face_colors: list[np.ndarray], K: np.ndarray, T_cam_from_world: np.ndarray,
          light_world: np.ndarray, shadow: np.ndarray | None = None) -> np.ndarray:
    """RGB (H, W, 3) uint8 of a scene render.

    face_colors[i] (F_i, 3) uint8 colours the faces of object mesh i; the mesh after the objects is the table.
    light_world (3,) is the unit direction towards the light; shadow (H, W) bool the pixels it does not reach.
    """
    H, W = render.depth_m.shape
    inst, prim = render.instance_id, render.primitive_id
    hit = inst >= 0
    table = inst == len(face_colors)
    base = np.zeros((H, W, 3), np.float64)
    for i, fc in enumerate(face_colors):
        on = inst == i
        base[on] = fc[prim[on]]
    light_cam = T_cam_from_world[:3, :3] @ light_world
    lambert = np.clip(render.normals_cam @ light_cam, 0.0, 1.0)
    if shadow is not None:
        lambert = np.where(shadow, 0.0, lambert)
    shade_f = AMBIENT + DIFFUSE * lambert
    if np.any(table):
        pts_cam, uv = backproject(render.depth_m, K, table)
        base[uv[:, 1], uv[:, 0]] = np.array(TABLE_COLOR, float) * _wood(
            transform_points(invert_T(T_cam_from_world), pts_cam))[:, None]
    rgb = base * shade_f[..., None]
    rows = np.linspace(0.0, 1.0, H)[:, None, None]
    sky = (1 - rows) * np.array(BACKGROUND_TOP, float) + rows * np.array(BACKGROUND_BOTTOM, float)
    rgb = np.where(hit[..., None], rgb, np.broadcast_to(sky, (H, W, 3)))
    return np.clip(np.rint(rgb), 0, 255).astype(np.uint8)
