"""`world` on a 1280×720 depth (table, floor, wall, boxes; 2 mm noise) against Open3D's `segment_plane`
alone on the same cloud: our whole estimate (flying pixels, candidate planes, support scoring, refinement,
frame) as a ratio to one plain RANSAC plane."""

from __future__ import annotations

import time

import numpy as np
import trimesh

from bopask.geometry import backproject, invert_T, make_T, transform_points
from bopask.render import render_scene
from bopask.world.plane import world_from_depth

W, H = 1280, 720
K = np.array([[900.0, 0, 640], [0, 900.0, 360], [0, 0, 1]])


def _box(lo, hi) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return trimesh.creation.box(extents=hi - lo, transform=make_T(np.eye(3), (lo + hi) / 2))


def scene_depth(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Depth (H, W) [m] and the true T_world_from_cam of a table-top view."""
    rng = np.random.default_rng(seed)
    eye, target = np.array([0.0, -0.9, 0.7]), np.array([0.0, 0.1, 0.0])
    f = (target - eye) / np.linalg.norm(target - eye)
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    T_wc = make_T(np.stack([r, np.cross(f, r), f], 1), eye)
    meshes = [_box([-0.7, -0.45, -0.04], [0.7, 0.45, 0.0]), _box([-4, -4, -0.76], [4, 4, -0.75]),
              _box([-4, 1.2, -0.75], [4, 1.25, 1.5])]
    for _ in range(8):
        c = rng.uniform([-0.5, -0.3], [0.5, 0.3])
        s = rng.uniform([0.04, 0.04, 0.05], [0.15, 0.12, 0.25])
        meshes.append(_box([c[0] - s[0] / 2, c[1] - s[1] / 2, 0.0], [c[0] + s[0] / 2, c[1] + s[1] / 2, s[2]]))
    T_cw = invert_T(T_wc)
    d = render_scene([(transform_points(T_cw, np.asarray(m.vertices)), np.asarray(m.faces)) for m in meshes],
                     K, W, H).depth_m
    d = np.where(d > 0, d + rng.normal(0, 0.002, d.shape), 0).astype(np.float32)
    return d, T_wc


def main() -> None:
    import open3d as o3d

    depth, T_wc = scene_depth()
    pts, _ = backproject(depth, K)
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    world_from_depth(depth, K)  # warm-up (imports, caches)
    t0 = time.perf_counter()
    pc.segment_plane(distance_threshold=0.01, ransac_n=3, num_iterations=1000)
    t_o3d = time.perf_counter() - t0
    t0 = time.perf_counter()
    est = world_from_depth(depth, K)
    t_world = time.perf_counter() - t0
    ang = np.degrees(np.arccos(np.clip(est.table_normal_cam @ T_wc[2, :3], -1, 1)))
    print(f"cloud: {len(pts)} points ({W}x{H})")
    print(f"open3d segment_plane (1000 iterations, 1 cm): {t_o3d * 1e3:.0f} ms")
    print(f"bopask world_from_depth:                     {t_world * 1e3:.0f} ms")
    print(f"ratio world / segment_plane: {t_world / t_o3d:.2f}")
    print(f"accuracy: up-vector {ang:.3f} deg, camera height {abs(est.camera_height_m - T_wc[2, 3]) * 1e3:.2f} mm")


if __name__ == "__main__":
    main()
