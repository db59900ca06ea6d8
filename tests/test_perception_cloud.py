"""Clouds from depth: flying pixels, voxels, outliers, normals, fusion — against known geometry."""

from __future__ import annotations

import numpy as np

from bopask.geometry import make_T, transform_points
from bopask.perception.cloud import (
    depth_to_cloud,
    estimate_normals,
    flying_pixels,
    fuse_views,
    object_cloud,
    outlier_mask,
    remove_outliers,
    voxel_down,
    voxel_down_normals,
)

K = np.array([[300.0, 0, 80], [0, 300.0, 60], [0, 0, 1]])


def test_flying_pixels_at_a_depth_step_only():
    d = np.full((120, 160), 1.0, np.float32)
    d[:, 80:] = 1.5  # a 0.5 m step between columns 79 and 80
    d[10, 10] = 0  # invalid pixel: its neighbours are not flagged for it
    fly = flying_pixels(d)
    assert fly[:, 79].all() and fly[:, 80].all()
    assert fly.sum() == 2 * 120
    pts, uv = depth_to_cloud(d, K)
    assert len(pts) == 120 * 160 - 1 - 2 * 120
    assert not np.any((uv[:, 0] == 79) | (uv[:, 0] == 80))


def test_depth_to_cloud_backprojects_with_K():
    d = np.zeros((120, 160), np.float32)
    d[60, 80] = 2.0
    d[0, 0] = 1.0
    pts, uv = depth_to_cloud(d, K, drop_flying=False)
    np.testing.assert_allclose(pts[uv[:, 0] == 80][0], [0, 0, 2.0])
    np.testing.assert_allclose(pts[uv[:, 0] == 0][0], [-80 / 300, -60 / 300, 1.0])


def test_voxel_down_averages_per_cell():
    pts = np.array([[0.001, 0.001, 0.001], [0.005, 0.005, 0.005], [0.013, 0.0, 0.0], [-0.001, 0, 0]])
    out = voxel_down(pts, 0.006)
    assert len(out) == 3
    np.testing.assert_allclose(sorted(out[:, 0]), [-0.001, 0.003, 0.013])
    n = np.tile([0.0, 0.0, 1.0], (4, 1))
    p2, n2 = voxel_down_normals(pts, n, 0.006)
    np.testing.assert_allclose(p2, out)
    np.testing.assert_allclose(n2, np.tile([0, 0, 1.0], (3, 1)))


def test_outliers_far_from_mean_and_isolated_points_removed():
    rng = np.random.default_rng(0)
    blob = rng.normal(0, 0.02, (500, 3))
    far = np.array([[0.5, 0, 0]])  # beyond 0.3 m from the mean
    lone = np.array([[0.2, 0.0, 0.0]])  # within 0.3 m, but nothing near it
    pts = np.concatenate([blob, far, lone])
    keep = outlier_mask(pts)
    assert not keep[-2] and not keep[-1]
    assert keep[:500].mean() > 0.95
    assert len(remove_outliers(pts)) == keep.sum()


def test_normals_of_a_plane_face_the_camera():
    rng = np.random.default_rng(1)
    xy = rng.uniform(-0.3, 0.3, (2000, 2))
    n_true = np.array([0.0, -0.6, -0.8])  # tilted table seen from above, normal towards the origin
    u = np.array([1.0, 0, 0])
    v = np.cross(n_true, u)
    pts = np.array([0, 0.3, 1.0]) + xy[:, :1] * u + xy[:, 1:] * v
    n = estimate_normals(pts, k=20)
    assert np.all(n @ n_true > 0.999)


def test_fuse_views_maps_to_world_and_merges_duplicates():
    pts_cam = np.array([[0.0, 0.0, 1.0], [0.1, 0.0, 1.0]])
    T1 = make_T(np.eye(3), [0, 0, 0])
    T2 = make_T(np.eye(3), [0.1, 0, 0])  # second camera 0.1 m to the right sees the same points shifted
    world = fuse_views([(pts_cam, T1), (pts_cam - [0.1, 0, 0], T2)], voxel_m=0.006)
    assert len(world) == 2
    np.testing.assert_allclose(np.sort(world[:, 0]), [0.0, 0.1], atol=1e-9)
    raw = fuse_views([(pts_cam, T1)], voxel_m=None)
    np.testing.assert_allclose(raw, transform_points(T1, pts_cam))


def test_object_cloud_keeps_mask_and_drops_far_outlier():
    d = np.full((120, 160), 1.0, np.float32)
    mask = np.zeros((120, 160), bool)
    mask[40:80, 60:100] = True
    d[60, 70] = 2.0  # a spike 1 m behind, inside the mask
    pts = object_cloud(d, K, mask)
    assert np.all(np.abs(pts[:, 2] - 1.0) < 1e-6)
    assert len(pts) > 0.9 * mask.sum()
