"""Planned paths on synthetic scenes, checked against the meshes themselves (trimesh closest points)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from bopask.geometry import invert_T, make_T
from bopask.io.models import ModelInfo, ObjectModel
from bopask.plan.api import PlanConfig, plan_path
from bopask.plan.collision import sample_segments
from bopask.scene import Layout, SceneObject
from helpers_plan import plan_all_pairs


def _model(k: int, mesh: trimesh.Trimesh) -> ObjectModel:
    v = np.asarray(mesh.vertices)
    info = ModelInfo(k, float(np.linalg.norm(np.ptp(v, 0))), v.min(0), np.ptp(v, 0))
    return ObjectModel(k, v, np.asarray(mesh.faces), info)


def _rot_z(a: float) -> np.ndarray:
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


def wall_layout() -> Layout:
    """Two small cubes 40 cm apart with a 30 cm wall between them and two side walls: a path must climb."""
    parts = [((0.05, 0.05, 0.05), (0.0, 0.0)), ((0.05, 0.05, 0.05), (0.4, 0.0)), ((0.04, 0.3, 0.3), (0.2, 0.0)),
             ((0.3, 0.04, 0.3), (0.2, 0.2)), ((0.3, 0.04, 0.3), (0.2, -0.2))]
    objs = [SceneObject(k + 1, 0, make_T(np.eye(3), (x, y, s[2] / 2)), _model(k + 1, trimesh.creation.box(s)))
            for k, (s, (x, y)) in enumerate(parts)]
    return Layout("wall", objs, [])


def clutter_layout(seed: int, n: int = 8) -> Layout:
    """n boxes and cylinders of random size and yaw on a 50 cm square, footprints 2 cm apart at least."""
    rng = np.random.default_rng(seed)
    objs: list[SceneObject] = []
    placed: list[tuple[np.ndarray, float]] = []
    while len(objs) < n:
        h = rng.uniform(0.04, 0.3)
        if rng.random() < 0.5:
            mesh = trimesh.creation.box((rng.uniform(0.03, 0.1), rng.uniform(0.03, 0.1), h))
        else:
            mesh = trimesh.creation.cylinder(rng.uniform(0.02, 0.05), h, sections=24)
        r = float(np.linalg.norm(np.asarray(mesh.vertices)[:, :2], axis=1).max())
        xy = rng.uniform(-0.25, 0.25, 2)
        if any(np.linalg.norm(xy - c) < r + rc + 0.02 for c, rc in placed):
            continue
        placed.append((xy, r))
        T = make_T(_rot_z(rng.uniform(0, np.pi)), (xy[0], xy[1], h / 2))
        objs.append(SceneObject(len(objs) + 1, 0, T, _model(len(objs) + 1, mesh)))
    return Layout(f"clutter{seed}", objs, [])


def mesh_distance(obj: SceneObject, points: np.ndarray, within_m: float = 0.03) -> np.ndarray:
    """Distance (P,) [m] of points (P, 3) to the object's mesh: exact (trimesh closest point on every
    triangle) within within_m of its box; beyond, the distance to the box, a lower bound."""
    v = obj.vertices_world()
    lo, hi = v.min(0), v.max(0)
    d = np.linalg.norm(np.maximum(np.maximum(lo - points, points - hi), 0), axis=1)
    near = np.flatnonzero(d < within_m)
    tri = v[obj.model.faces]  # (F, 3, 3)
    for s in range(0, len(near), 200):
        k = near[s:s + 200]
        p = np.repeat(points[k], len(tri), 0)
        cp = trimesh.triangles.closest_point(np.tile(tri, (len(k), 1, 1)), p)
        d[k] = np.linalg.norm(cp - p, axis=1).reshape(len(k), len(tri)).min(1)
    return d


def path_figures(layout: Layout, path: np.ndarray, i: int, j: int) -> dict:
    """What the issue asks of a path, measured independently of the planner's own collision world."""
    pts = sample_segments(path[:-1], path[1:], 0.002)[0]
    away = (np.linalg.norm(pts - path[0], axis=1) > 0.05) & (np.linalg.norm(pts - path[-1], axis=1) > 0.05)
    others = [k for k in range(len(layout.objects)) if k not in (i, j)]
    clear = min((mesh_distance(layout.objects[k], pts[away]).min() for k in others if away.any()), default=np.inf)
    ci, cj = layout.objects[i].center_world(), layout.objects[j].center_world()
    return {"clearance_m": clear, "waypoints": len(path), "z_min_m": pts[:, 2].min(),
            "end_err_m": max(np.linalg.norm(path[0, :2] - ci[:2]), np.linalg.norm(path[-1, :2] - cj[:2])),
            "start_above": path[0, 2] > layout.objects[i].aabb_world()[1][2],
            "goal_above": path[-1, 2] > layout.objects[j].aabb_world()[1][2]}


def assert_good(f: dict) -> None:
    assert f["clearance_m"] >= 0.02, f
    assert f["waypoints"] <= 20, f
    assert f["z_min_m"] > 0.0, f
    assert f["end_err_m"] <= 0.03, f
    assert f["start_above"] and f["goal_above"], f


@pytest.mark.parametrize("backend", ["rrt", "ompl-rrt", "ompl-rrtconnect"])
def test_path_climbs_over_the_wall(backend):
    lay = wall_layout()
    path = plan_path(lay, 0, 1, PlanConfig(backend=backend), seed=3)
    assert path is not None
    assert_good(path_figures(lay, path, 0, 1))
    # Where it crosses the wall's plane x = 0.2 it is over the wall or beyond the side walls, not through.
    pts = sample_segments(path[:-1], path[1:], 0.001)[0]
    cross = pts[np.argmin(np.abs(pts[:, 0] - 0.2))]
    assert cross[2] > 0.3 + 0.02 or abs(cross[1]) > 0.22, cross


def test_all_pairs_in_clutter_keep_clearance_from_meshes():
    for seed in (0, 1):
        lay = clutter_layout(seed)
        paths = plan_all_pairs(lay, seed=seed)
        assert len(paths) == 8 * 7
        assert all(p is not None for p in paths.values())
        for (i, j), p in paths.items():
            assert_good(path_figures(lay, p, i, j))


def test_same_seed_same_bytes_and_seeds_differ():
    lay = wall_layout()
    a = plan_path(lay, 0, 1, seed=5)
    b = plan_path(lay, 0, 1, seed=5)
    assert a.tobytes() == b.tobytes()
    assert any(plan_path(lay, 0, 1, seed=s).tobytes() != a.tobytes() for s in (6, 7, 8))


def test_cloud_only_obstacle_is_avoided():
    """A capture: objects are depth points without meshes, and a pole that is in the scene cloud only."""
    lay = wall_layout()
    objs = [SceneObject(o.obj_id, 0, np.eye(4), None, np.asarray(trimesh.Trimesh(o.vertices_world(), o.model.faces)
                                                               .sample(3000, seed=1)))
            for o in lay.objects[:2]]
    pole = np.column_stack([np.full(400, 0.2), np.full(400, 0.0), np.linspace(0.0, 0.4, 400)])
    pole = (pole[:, None, :] + np.array([[0, 0, 0], [0.01, 0, 0], [0, 0.01, 0]])[None]).reshape(-1, 3)
    cloud = np.concatenate([objs[0].points_world, objs[1].points_world, pole])
    cap = Layout("capture", objs, [], scene_points_world=cloud)
    path = plan_path(cap, 0, 1, seed=0)
    assert path is not None
    pts = sample_segments(path[:-1], path[1:], 0.002)[0]
    assert cKDTree(pole).query(pts)[0].min() >= 0.02
    assert len(path) > 2  # the straight line at lift height would hit the pole


def test_target_in_a_well_gives_none_under_a_low_ceiling():
    """The target stands in a square well of 30 cm walls: reachable over them, not when the ceiling is lower."""
    walls = [((0.24, 0.02, 0.3), (0.4, 0.11)), ((0.24, 0.02, 0.3), (0.4, -0.11)),
             ((0.02, 0.2, 0.3), (0.29, 0.0)), ((0.02, 0.2, 0.3), (0.51, 0.0))]
    lay = wall_layout()
    objs = lay.objects[:2] + [SceneObject(k + 3, 0, make_T(np.eye(3), (x, y, sz[2] / 2)),
                                          _model(k + 3, trimesh.creation.box(sz))) for k, (sz, (x, y)) in enumerate(walls)]
    well = Layout("well", objs, [])
    path = plan_path(well, 0, 1, PlanConfig(max_iters=4000))
    assert path is not None and path[:, 2].max() > 0.32
    assert plan_path(well, 0, 1, PlanConfig(max_iters=4000, bounds_margin_m=0.01)) is None


def test_synth_frames_all_pairs(synth_root):
    from bopask.io.bop import BopDataset
    from helpers_layout import layout_from_frame

    ds = BopDataset(synth_root)
    split = ds.splits()[0]
    scene = ds.scene(split, ds.scene_ids(split)[0])
    frame = next(iter(scene.frames()))
    lay = layout_from_frame(frame, ds.models, invert_T(frame.camera.T_cam_from_world))
    paths = plan_all_pairs(lay, seed=0)
    n = len(lay.objects)
    assert len(paths) == n * (n - 1)
    assert sum(p is not None for p in paths.values()) == len(paths)
    for (i, j), p in paths.items():
        assert_good(path_figures(lay, p, i, j))


def test_real_lmo_depth_frame_keeps_clear_of_cloud_and_meshes(lmo_root):
    """LM-O frame 3 (real depth, 8 cluttered objects): every pair avoids the measured cloud and the GT meshes
    (full meshes of ~20k triangles: measured with Open3D's exact distance rather than triangle by triangle)."""
    from bopask.io.bop import BopDataset
    from bopask.plan.verify import ObjectClearance
    from bopask.world.layouts import scene_layouts

    lay = scene_layouts(BopDataset(lmo_root), "test", 2, frames=[3])[0]
    assert lay.scene_points_world is not None
    tree = cKDTree(lay.scene_points_world[lay.scene_points_world[:, 2] >= 0.01])  # the table is the plane z = 0
    paths = plan_all_pairs(lay, seed=0)
    assert all(p is not None for p in paths.values())
    meshes = ObjectClearance(lay)
    for (i, j), p in paths.items():
        pts = sample_segments(p[:-1], p[1:], 0.002)[0]
        assert tree.query(pts)[0].min() >= 0.02
        assert meshes.min_distance(pts, 0.05) >= 0.02
        assert len(p) <= 20 and pts[:, 2].min() > 0
        for k, end in ((i, p[0]), (j, p[-1])):
            assert np.linalg.norm(end[:2] - lay.objects[k].center_world()[:2]) <= 0.03


def box_distance(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Distance (B, P) [m] of points (P, 3) to each axis-aligned box [lo, hi] (B, 3) (0 inside)."""
    out = np.maximum(np.maximum(lo[:, None] - points[None], points[None] - hi[:, None]), 0.0)
    return np.linalg.norm(out, axis=-1)


def test_the_carried_object_keeps_clearance_not_just_its_bottom_centre():
    """The path carries the moved object's bottom centre; its whole box, moved along the path, keeps the
    clearance from the surface of every other object (2000 samples of each mesh, and its vertices)."""
    for seed in (0, 1):
        lay = clutter_layout(seed)
        surfaces = [np.concatenate([trimesh.Trimesh(o.vertices_world(), o.model.faces).sample(2000, seed=1),
                                    o.vertices_world()]) for o in lay.objects]
        paths = plan_all_pairs(lay, seed=seed)
        for (i, j), p in paths.items():
            lo, hi = lay.objects[i].aabb_world()
            half = np.array([*(hi[:2] - lo[:2]) / 2, 0.0])
            pts = sample_segments(p[:-1], p[1:], 0.005)[0]  # bottom centres
            box_lo, box_hi = pts - half, pts + half + [0.0, 0.0, hi[2] - lo[2]]
            for k, surf in enumerate(surfaces):
                if k != i:
                    assert box_distance(surf, box_lo, box_hi).min() >= 0.02 - 1e-6, (seed, i, j, k)
