"""Planning benchmark: our batched RRT against OMPL's RRT (and RRTConnect) on the same 100 queries.

Ten layouts, each with one shared collision world: table-top scenes of the synthetic catalogue
(bopask.synth's models and placement, 8 objects), obstacle courses (two small cubes with walls and
pillars of 20-35 cm between them), and the same courses as a capture sees them (objects are only
surface points, plus a noisy table: the occupancy grid decides). Ten ordered object pairs per layout. Every planner's raw path goes
through the same simplification (shortcut + RDP 3 cm, re-checked). Reported: success rate, median
planning time (raw planner; with simplification in brackets), median path length and waypoints over
the queries all planners solved, and ours / OMPL-RRT ratios.
"""

from __future__ import annotations

import time

import numpy as np
import trimesh

from bopask.geometry import make_T
from bopask.io.models import ModelInfo, ObjectModel
from bopask.plan.api import LayoutPlanner, PlanConfig
from bopask.plan.ompl_backend import ompl_plan
from bopask.plan.rrt import rrt
from bopask.plan.simplify import simplify_path
from bopask.scene import Layout, SceneObject, View

N_LAYOUTS = 10
PAIRS_PER_LAYOUT = 10


def _object(k: int, vertices: np.ndarray, faces: np.ndarray, T: np.ndarray) -> SceneObject:
    lo, hi = vertices.min(0), vertices.max(0)
    return SceneObject(k, 0, T, ObjectModel(k, vertices, faces, ModelInfo(k, float(np.linalg.norm(hi - lo)), lo, hi - lo)))


def tabletop_layout(seed: int, n: int = 8) -> Layout:
    from bopask.synth.catalogue import CATALOGUE
    from bopask.synth.meshes import make_model
    from bopask.synth.placement import choose_objects, place_objects

    rng = np.random.default_rng(seed)
    ids = choose_objects(rng, len(CATALOGUE), n)
    models = {i: make_model(i, CATALOGUE[i - 1]) for i in set(ids)}
    objs = [_object(p.obj_id, models[p.obj_id].vertices_m, models[p.obj_id].faces, p.T_world_from_model)
            for p in place_objects(rng, models, ids)]
    return Layout(f"tabletop{seed}", objs, [])


def course_layout(seed: int) -> Layout:
    """Two 5 cm cubes 50 cm apart; between them walls and pillars of random pose and height."""
    rng = np.random.default_rng(seed)
    cube = trimesh.creation.box((0.05, 0.05, 0.05))
    objs = [_object(1, np.asarray(cube.vertices), np.asarray(cube.faces), make_T(np.eye(3), (-0.25, 0, 0.025))),
            _object(2, np.asarray(cube.vertices), np.asarray(cube.faces), make_T(np.eye(3), (0.25, 0, 0.025)))]
    for k in range(int(rng.integers(3, 7))):
        h = rng.uniform(0.2, 0.35)
        m = trimesh.creation.box((0.03, rng.uniform(0.15, 0.4), h)) if k % 2 == 0 else \
            trimesh.creation.cylinder(rng.uniform(0.02, 0.05), h, sections=16)
        a = rng.uniform(-0.5, 0.5)
        R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
        xy = rng.uniform([-0.12, -0.2], [0.12, 0.2])
        objs.append(_object(k + 3, np.asarray(m.vertices), np.asarray(m.faces), make_T(R, (xy[0], xy[1], h / 2))))
    return Layout(f"course{seed}", objs, [])


def as_capture(lay: Layout, seed: int) -> Layout:
    """The layout as one depth camera sees it: no meshes, objects are their surface points facing the
    camera, the scene cloud adds a noisy table; the view lets the planner block what the objects hide."""
    from bopask.geometry import invert_T
    from bopask.synth.cameras import intrinsics, look_at

    rng = np.random.default_rng(seed)
    eye = np.array([0.0, -0.7, 0.75])
    T_world_from_cam = invert_T(look_at(eye, np.array([0.0, 0.0, 0.05])))
    objs = []
    for k, o in enumerate(lay.objects):
        mesh = trimesh.Trimesh(o.vertices_world(), o.model.faces)
        pts, face = trimesh.sample.sample_surface(mesh, 6000, seed=seed + k)
        front = np.einsum("ij,ij->i", mesh.face_normals[face], eye - pts) > 0
        objs.append(SceneObject(o.obj_id, 0, np.eye(4), None, np.asarray(pts[front])))
    table = np.column_stack([rng.uniform(-0.6, 0.6, (40000, 2)), rng.normal(0, 0.002, 40000)])
    cloud = np.concatenate([*(o.points_world for o in objs), table])
    view = View(0, intrinsics(640, 480), 640, 480, T_world_from_cam, {}, None)
    return Layout(f"{lay.key}/capture", objs, [view], scene_points_world=cloud)


def _length(p: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def main() -> None:
    cfg = PlanConfig()
    planners = {
        "ours-rrt": lambda w, ws, s, g, q: rrt(w, ws, s, g, np.random.default_rng(q), goal_bias=cfg.goal_bias,
                                               step_m=cfg.step_m, max_iters=cfg.max_iters, batch=cfg.batch,
                                               above_frac=cfg.above_frac),
        "ompl-rrt": lambda w, ws, s, g, q: ompl_plan(w, ws, s, g, q, "rrt", goal_bias=cfg.goal_bias,
                                                     step_m=cfg.step_m, time_limit_s=2.0),
        "ompl-rrtconnect": lambda w, ws, s, g, q: ompl_plan(w, ws, s, g, q, "rrtconnect", step_m=cfg.step_m,
                                                            time_limit_s=2.0),
    }
    res = {k: {"ok": [], "t": [], "ts": [], "len": [], "wp": []} for k in planners}
    build = []
    q = 0
    for li in range(N_LAYOUTS):
        kind = ("tabletop", "course", "capture")[li % 3]
        lay = tabletop_layout(li) if kind == "tabletop" else course_layout(li)
        lay = as_capture(lay, li) if kind == "capture" else lay
        t0 = time.perf_counter()
        lp = LayoutPlanner(lay, cfg)
        lp.world(0)  # the collision world of one moved object (each moved object has its own)
        build.append(time.perf_counter() - t0)
        ws = lp.ws
        # Each planner gets its own worlds: the occupancy grid caches the voxels a planner has touched.
        own = {name: LayoutPlanner(lay, cfg) for name in planners}
        rng = np.random.default_rng(100 + li)
        n = len(lay.objects)
        pairs = [] if kind == "tabletop" else [(0, 1), (1, 0)]
        while len(pairs) < PAIRS_PER_LAYOUT:
            i, j = (int(x) for x in rng.choice(n if kind == "tabletop" else 2, 2, replace=False))
            pairs.append((i, j))
        for i, j in pairs:
            s, g = lp.end_point(i, i), lp.end_point(j, i)
            for name, fn in planners.items():
                r = res[name]
                t0 = time.perf_counter()
                raw = fn(own[name].world(i), ws, s, g, q) if s is not None and g is not None else None
                t1 = time.perf_counter()
                path = simplify_path(raw, own[name].world(i), cfg.rdp_tol_m) if raw is not None else None
                t2 = time.perf_counter()
                r["ok"].append(path is not None)
                r["t"].append(t1 - t0)
                r["ts"].append(t2 - t0)
                r["len"].append(_length(path) if path is not None else np.nan)
                r["wp"].append(len(path) if path is not None else np.nan)
            q += 1
    both = np.all([res[k]["ok"] for k in planners], axis=0)
    print(f"{q} queries on {N_LAYOUTS} layouts; layout planner build median {np.median(build) * 1e3:.1f} ms, "
          f"max {np.max(build) * 1e3:.1f} ms")
    print(f"{'planner':16s} {'success':>8s} {'median ms':>18s} {'median len m':>13s} {'median wp':>10s}")
    fig = {}
    for k, r in res.items():
        a = {x: np.asarray(v, float) for x, v in r.items()}
        fig[k] = (a["ok"].mean(), np.median(a["t"]), np.median(a["ts"]), np.nanmedian(a["len"][both]),
                  np.nanmedian(a["wp"][both]))
        print(f"{k:16s} {fig[k][0]:8.2f} {fig[k][1] * 1e3:8.2f} ({fig[k][2] * 1e3:7.2f}) {fig[k][3]:13.3f} "
              f"{fig[k][4]:10.1f}")
    o, r = fig["ours-rrt"], fig["ompl-rrt"]
    print(f"ratios ours / OMPL-RRT: success {o[0] / r[0]:.2f}, median time {o[1] / r[1]:.2f} "
          f"(with simplification {o[2] / r[2]:.2f}), median length {o[3] / r[3]:.2f}  "
          f"(speed-up x{r[1] / o[1]:.1f})")
