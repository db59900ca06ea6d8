"""Collision world: box slab test, occupancy grid and segment checks against brute-force geometry."""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

from bopask.geometry import make_T
from bopask.io.models import ModelInfo, ObjectModel
from bopask.plan.collision import CollisionWorld, sample_segments, segments_hit_boxes
from bopask.plan.occupancy import OccupancyGrid
from bopask.scene import Layout, SceneObject


def _box_object(k: int, size: tuple[float, float, float], xyz: tuple[float, float, float]) -> SceneObject:
    m = trimesh.creation.box(size)
    v = np.asarray(m.vertices)
    info = ModelInfo(k, float(np.linalg.norm(size)), v.min(0), v.max(0) - v.min(0))
    return SceneObject(k, 0, make_T(np.eye(3), xyz), ObjectModel(k, v, np.asarray(m.faces), info))


def test_slab_test_matches_dense_sampling():
    rng = np.random.default_rng(0)
    lo = rng.uniform(-0.5, 0.3, (5, 3))
    hi = lo + rng.uniform(0.05, 0.3, (5, 3))
    a = rng.uniform(-0.6, 0.7, (400, 3))
    b = rng.uniform(-0.6, 0.7, (400, 3))
    b[:20, 1] = a[:20, 1]  # axis-parallel segments exercise the d = 0 branch
    pts, seg = sample_segments(a, b, 1e-3)
    inside = np.any(np.all((pts[:, None] >= lo[None]) & (pts[:, None] <= hi[None]), -1), 1)
    truth = np.bincount(seg, weights=inside, minlength=len(a)) > 0
    got = segments_hit_boxes(a, b, lo, hi)
    # Dense samples can only miss grazing hits: every sampled hit is found, and misses are rare.
    assert np.all(got[truth])
    assert (got & ~truth).sum() <= 2


def test_grid_free_points_keep_the_radius_and_far_points_are_free():
    rng = np.random.default_rng(1)
    cloud = rng.uniform([0.1, 0.1, 0.05], [0.3, 0.3, 0.25], (500, 3))
    lo, hi = np.zeros(3), np.full(3, 0.4)
    grid = OccupancyGrid.build(cloud, lo, hi, 0.005, 0.02)
    q = rng.uniform(-0.05, 0.45, (20000, 3))  # some outside the grid: the k-d tree answers there
    d = cdist(q, cloud).min(1)
    free = grid.points_free(q)
    assert d[free].min() > 0.02
    # Not too cautious: beyond radius + 2 half-diagonals every point is free.
    assert np.all(free[d > 0.02 + 0.005 * np.sqrt(3)])
    assert not np.any(free[d <= 0.02])


def test_free_segments_keep_clearance_from_boxes_cloud_and_table():
    objs = [_box_object(1, (0.1, 0.1, 0.2), (0.0, 0.0, 0.1)), _box_object(2, (0.05, 0.05, 0.05), (0.3, 0.0, 0.025))]
    rng = np.random.default_rng(2)
    pole = np.column_stack([np.full(200, 0.15), np.full(200, 0.15), np.linspace(0.0, 0.3, 200)])  # cloud only
    lay = Layout("t", objs, [], scene_points_world=pole)
    world = CollisionWorld.from_layout(lay, (), 0.02, bounds=(np.array([-0.3, -0.3, 0]), np.array([0.6, 0.5, 0.5])))
    a = rng.uniform([-0.3, -0.3, 0.0], [0.6, 0.5, 0.5], (3000, 3))
    b = a + rng.normal(0, 0.08, (3000, 3))
    free = world.segments_free(a, b)
    assert 0.2 < free.mean() < 0.95
    pts, seg = sample_segments(a[free], b[free], 1e-3)
    assert cKDTree(pole).query(pts)[0].min() >= 0.02
    assert pts[:, 2].min() >= 0.02
    for o in objs:
        lo, hi = o.aabb_world()
        gap = np.linalg.norm(np.maximum(np.maximum(lo - pts, pts - hi), 0), axis=1)
        assert gap.min() >= 0.02
    # Every point of a free segment is a free point.
    assert world.points_free(pts).all()


def test_ignored_objects_and_their_cloud_are_not_obstacles():
    o = _box_object(1, (0.1, 0.1, 0.2), (0.0, 0.0, 0.1))
    cloud = np.asarray(trimesh.creation.box((0.1, 0.1, 0.2)).sample(2000, seed=0)) + [0, 0, 0.1]
    lay = Layout("t", [o], [], scene_points_world=cloud)
    bounds = (np.array([-0.3, -0.3, 0]), np.array([0.3, 0.3, 0.4]))
    centre = np.array([[0.0, 0.0, 0.1]])
    assert not CollisionWorld.from_layout(lay, (), 0.02, bounds=bounds).points_free(centre)[0]
    assert CollisionWorld.from_layout(lay, (0,), 0.02, bounds=bounds).points_free(centre)[0]


def test_shadow_lies_behind_the_seen_points_on_camera_rays():
    from bopask.plan.shadow import shadow_points

    cam = np.array([0.0, -0.6, 0.8])
    seen = np.array([[0.0, 0.0, 0.1], [0.05, 0.0, 0.05]])
    sh = shadow_points(seen, cam, 0.1, 0.005)
    assert len(sh) > 10
    assert sh[:, 2].min() >= 0.0
    # Each sample is on the ray of one seen point, beyond it, at most 10 cm further horizontally.
    d = seen - cam
    u = d / np.linalg.norm(d, axis=1, keepdims=True)
    rel = sh[:, None, :] - seen[None]
    t = np.einsum("sij,ij->si", rel, u)
    off = np.linalg.norm(rel - t[..., None] * u[None], axis=-1)
    k = off.argmin(1)
    assert off[np.arange(len(sh)), k].max() < 1e-9
    assert t[np.arange(len(sh)), k].min() > 0
    assert np.linalg.norm(rel[np.arange(len(sh)), k, :2], axis=1).max() <= 0.1 + 1e-9
