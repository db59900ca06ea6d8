"""Grasp sampling speed: median time per object on a 2k-point cloud and per BOP model (LM-O), the
vectorised pair scoring side by side with the plain-Python reference of the same scores, and the finger
closing side by side with the dense implementation it replaced (kept in the tests), both as ratios."""

from __future__ import annotations

import statistics
import time

import numpy as np
from tests.helpers_grasp_reference import pair_scores_reference

from bench import SHARED_DATA
from bopask.grasp.antipodal import antipodal_pairs, fibonacci_hemisphere, pair_scores
from bopask.grasp.closing import close_fingers
from bopask.grasp.frames import frames_around_axes
from bopask.grasp.gripper import FRANKA_HAND
from bopask.grasp.sampler import SamplerParams, sample_grasps

LMO = SHARED_DATA / "lmo"


def _can_cloud(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """n points (n, 3) [m] and normals on a 66 × 100 mm can (side and top)."""
    r, h = 0.033, 0.1
    th = rng.uniform(0, 2 * np.pi, n)
    z = rng.uniform(0, h, n)
    p = np.stack([r * np.cos(th), r * np.sin(th), z], 1)
    nrm = np.stack([np.cos(th), np.sin(th), np.zeros(n)], 1)
    top = rng.random(n) < 0.2
    rr = r * np.sqrt(rng.random(top.sum()))
    p[top] = np.stack([rr * np.cos(th[top]), rr * np.sin(th[top]), np.full(top.sum(), h)], 1)
    nrm[top] = [0, 0, 1]
    return p, nrm


def _timed(fn, repeat: int) -> float:
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def main() -> None:
    rng = np.random.default_rng(0)
    params = SamplerParams()
    # Scoring: one axis' full pairing, numpy vs plain Python, on the same 128 × 128 pairs.
    p, n = _can_cloud(2000, rng)
    g = np.array([1.0, 0, 0])
    neg, pos = np.flatnonzero(n @ g <= -0.95)[:128], np.flatnonzero(n @ g >= 0.95)[:128]
    args = (p[neg], n[neg], p[pos], n[pos])
    t_np = _timed(lambda: pair_scores(*args, g, 0.0, 0.07), 20)
    lists = [a.tolist() for a in args]
    t_py = _timed(lambda: pair_scores_reference(*lists, g.tolist(), 0.0, 0.07), 3)
    print(f"pair scoring {len(neg)}x{len(pos)} pairs: numpy {1e3 * t_np:.2f} ms, plain Python {1e3 * t_py:.1f} ms,"
          f" ratio {t_py / t_np:.0f}x")
    # Per-axis scoring of the whole sampler, vectorised vs. plain Python, extrapolated from one axis.
    print(f"all {params.n_axes} axes' scoring: numpy {params.n_axes * t_np:.3f} s, plain Python "
          f"{params.n_axes * t_py:.2f} s (ratio {t_py / t_np:.0f}x)")
    # Finger closing on the sampler's frames for the cloud, sparse patches vs. the dense reference.
    from tests.helpers_closing import close_fingers_reference

    pairs, _, _ = antipodal_pairs(p, n, fibonacci_hemisphere(params.n_axes), FRANKA_HAND.min_width_m,
                                  FRANKA_HAND.max_width_m - 2 * params.min_clearance_m, np.random.default_rng(1),
                                  params.normal_dot_min, params.max_side, params.pairs_per_axis)
    T, pair = frames_around_axes(pairs, params.n_approaches)
    close_args = (T, FRANKA_HAND.opening_m(np.linalg.norm(pairs[:, 1] - pairs[:, 0], axis=1)[pair]), p, n,
                  FRANKA_HAND, params.min_depth_m, params.max_depth_m)
    t_new = _timed(lambda: close_fingers(*close_args), 5)
    t_ref = _timed(lambda: close_fingers_reference(*close_args), 5)
    print(f"close_fingers {len(T)} frames x {len(p)} points: sparse patches {1e3 * t_new:.0f} ms, dense reference "
          f"{1e3 * t_ref:.0f} ms, ratio {t_ref / t_new:.1f}x")
    t_cloud = _timed(lambda: sample_grasps(p, n, FRANKA_HAND, params, np.random.default_rng(1)), 3)
    print(f"full sampler on a 2k-point cloud (pairs, frames, closing, force closure): median {t_cloud:.2f} s/object")
    if (LMO / "models" / "models_info.json").is_file():
        from bopask.grasp.api import GraspConfig, model_surface_samples
        from bopask.io.bop import BopDataset
        from bopask.scene import SceneObject

        ds = BopDataset(LMO)
        cfg = GraspConfig()
        ts = []
        for oid in ds.models.obj_ids:
            obj = SceneObject(oid, 0, np.eye(4), ds.models.get(oid))
            t = time.perf_counter()
            pts, nrm = model_surface_samples(obj, cfg.n_points, cfg.seed)
            sample_grasps(pts, nrm, FRANKA_HAND, cfg.sampler_params(), np.random.default_rng(oid))
            ts.append(time.perf_counter() - t)
        print(f"per LM-O model ({len(ts)} models, surface sampling + sampler, cached afterwards): median "
              f"{statistics.median(ts):.2f} s, max {max(ts):.2f} s")
        # What `generate` pays per object once the model's grasps are cached: transform, table, scores,
        # exact mesh collisions with the neighbours, NMS (LM-O frame 3, a fresh layout each time).
        from tests.helpers_layout import layout_from_frame

        from bopask.grasp.api import object_grasps
        from bopask.world.plane import world_from_depth

        fr = ds.scene("test", 2).frame(3)
        T_wc = world_from_depth(fr.depth_m(), fr.camera.K).T_world_from_cam
        lay = layout_from_frame(fr, ds.models, T_wc, "depth")
        for i in range(len(lay.objects)):
            object_grasps(lay, i)  # warm the model caches
        per = []
        for _ in range(3):
            lay = layout_from_frame(fr, ds.models, T_wc, "depth")
            for i in range(len(lay.objects)):
                t = time.perf_counter()
                object_grasps(lay, i)
                per.append(time.perf_counter() - t)
        print(f"object_grasps on a cached model (LM-O frame 3, {len(lay.objects)} objects): median "
              f"{1e3 * statistics.median(per):.1f} ms, max {1e3 * max(per):.1f} ms per object")


if __name__ == "__main__":
    main()
