"""The Panda arm (IK by mink) against the floating hand on the same grasps: each object's top-1 planned
grasp on synthetic scenes (`bopask synth`, seed 5) tried both ways, side by side; how many of those
grasps the arm cannot reach (IK failure); time per trial; and the IK's reach over top-down poses at
growing distance from the base (the Panda reaches 0.855 m to the flange)."""

from __future__ import annotations

import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

SCENES, OBJECTS = 10, 6


def main() -> None:
    from bopask.sim.panda import panda_urdf

    if panda_urdf() is None:
        print("skipped: the Panda model needs the `pybullet` package")
        return
    from bopask.geometry import make_T
    from bopask.grasp.api import object_grasps
    from bopask.sim.build import build_scene
    from bopask.sim.config import SimConfig
    from bopask.sim.evaluate import dataset_layouts
    from bopask.sim.panda import Q_HOME
    from bopask.sim.trial import grasp_trial
    from bopask.synth import SynthConfig, synth

    cfg = SimConfig()
    rows = []  # (floating ok, arm ok, arm reachable)
    from bopask.sim.komo import komo_available

    secs = {"none": 0.0, "mink": 0.0} | ({"komo": 0.0} if komo_available() else {})
    komo_ok = []
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "synth"
        synth(SynthConfig(out=root, scenes=SCENES, frames=1, objects=OBJECTS, seed=5))
        for layout in dataset_layouts(root, "test"):
            scenes = {arm: build_scene(layout, cfg=replace(cfg, arm=arm)) for arm in secs}
            for i in range(len(layout.objects)):
                grasps = object_grasps(layout, i)
                if not grasps:
                    continue
                res = {}
                for arm, scene in scenes.items():
                    t = time.perf_counter()
                    res[arm] = grasp_trial(scene, i, grasps[0])
                    secs[arm] += time.perf_counter() - t
                rows.append((res["none"].success, res["mink"].success, res["mink"].reachable))
                if "komo" in res:
                    komo_ok.append((res["komo"].success, res["komo"].reachable))
                if not res["mink"].reachable or res["none"].success != res["mink"].success:
                    p = (np.linalg.inv(scenes["mink"].driver.T_world_from_base) @ grasps[0].T_world_from_grasp)[:3]
                    print(f"  {layout.key} #{i}: floating {res['none'].success}, arm {res['mink'].success}, "
                          f"reachable {res['mink'].reachable}; grasp at {np.round(p[:, 3], 2)} m from the base, "
                          f"approach {np.round(p[:, 2], 2)}")
        ik = scenes["mink"].driver.ik
        T_base = scenes["mink"].driver.T_world_from_base
    a = np.array(rows, bool)
    n = len(a)
    reach = a[:, 2]
    print(f"{n} objects with a top-1 grasp ({SCENES} synthetic scenes)")
    print(f"grasp success: floating hand {a[:, 0].mean():.1%}, arm (mink) {a[:, 1].mean():.1%}")
    print(f"arm IK failures (unreachable grasps): {(~reach).sum()}/{n} = {(~reach).mean():.1%}")
    if reach.any():
        print(f"on the {reach.sum()} reachable grasps: floating {a[reach, 0].mean():.1%}, arm {a[reach, 1].mean():.1%}; "
              f"agree on {(a[reach, 0] == a[reach, 1]).mean():.1%}")
    print(f"time per trial: floating {secs['none'] / n * 1000:.0f} ms, arm {secs['mink'] / n * 1000:.0f} ms "
          f"(ratio {secs['mink'] / max(secs['none'], 1e-9):.1f}x)")

    if komo_ok:
        k = np.array(komo_ok, bool)
        print(f"arm (KOMO): success {k[:, 0].mean():.1%}, unreachable {(~k[:, 1]).mean():.1%}, "
              f"{secs['komo'] / n * 1000:.0f} ms per trial")
    R_down = np.stack([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]], axis=1)
    rng = np.random.default_rng(0)
    t = time.perf_counter()
    for r_lo in (0.3, 0.5, 0.7, 0.8, 0.9):
        ok = []
        for _ in range(40):
            phi, z, yaw = rng.uniform(-np.pi / 2, np.pi / 2), rng.uniform(0.02, 0.3), rng.uniform(-np.pi, np.pi)
            rr = r_lo + rng.uniform(0, 0.1)
            Rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
            T = T_base @ make_T(Rz @ R_down, [rr * np.cos(phi), rr * np.sin(phi), z])
            ok.append(any(ik.solve(T @ F, Q_HOME).converged for F in (np.eye(4), np.diag([-1.0, -1, 1, 1]))))
        print(f"IK top-down poses (or turned 180°) {r_lo:.1f}–{r_lo + 0.1:.1f} m from the base, z 0.02–0.3 m, any yaw: "
              f"{np.mean(ok):.0%} solved")
    print(f"IK: {(time.perf_counter() - t) / 200 * 1000:.1f} ms per pose (1–2 cold solves)")


if __name__ == "__main__":
    main()
