"""Simulator speed: grasp trials / s and pick-and-place / s on a box-and-can scene, beside MuJoCo's raw
mj_step rate on the same model (the floor: a trial is a fixed number of physics steps)."""

from __future__ import annotations

import time

import numpy as np
import trimesh


def _scene():
    from bopask.geometry import make_T
    from bopask.io.models import ModelInfo, ObjectModel
    from bopask.scene import Layout, SceneObject
    from bopask.sim.build import build_scene

    def model(mesh: trimesh.Trimesh, obj_id: int) -> ObjectModel:
        v = np.asarray(mesh.vertices, float)
        return ObjectModel(obj_id, v, np.asarray(mesh.faces, np.int64),
                           ModelInfo(obj_id, float(np.linalg.norm(np.ptp(v, 0))), v.min(0), np.ptp(v, 0)))

    box = SceneObject(1, 0, make_T(np.eye(3), [0, 0, 0.06]), model(trimesh.creation.box((0.05, 0.08, 0.12)), 1))
    can = SceneObject(2, 0, make_T(np.eye(3), [0.15, 0, 0.05]),
                      model(trimesh.creation.cylinder(radius=0.033, height=0.1, sections=32), 2))
    return build_scene(Layout("bench/box_and_can", [box, can], []))


def _rate(fn, n: int) -> tuple[float, float]:
    """(calls / s, physics steps per call) of fn over n calls."""
    t = time.perf_counter()
    steps = 0
    for _ in range(n):
        steps += fn()
    dt = time.perf_counter() - t
    return n / dt, steps / n


def main() -> None:
    import mujoco

    from bopask.geometry import make_T
    from bopask.grasp.types import Grasp
    from bopask.sim.place import pick_and_place
    from bopask.sim.trial import grasp_trial

    scene = _scene()
    R = np.stack([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]], axis=1)
    grasp = Grasp(make_T(R, [0, 0, 0.10]), 0.05, 1.0, np.zeros((2, 3)))
    path = np.array([[0, 0, 0.17], [0.15, 0.0, 0.16], [0.3, 0.0, 0.15]])

    def stepped(fn):
        def run() -> int:
            fn()  # every trial starts by resetting the data: its clock counts its own steps
            return round(scene.data.time / scene.cfg.timestep_s)
        return run

    trials, trial_steps = _rate(stepped(lambda: grasp_trial(scene, 0, grasp)), 10)
    places, place_steps = _rate(stepped(lambda: pick_and_place(scene, 0, grasp, path)), 5)
    def raw_rate(n: int = 3000) -> float:
        t = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(scene.model, scene.data)
        return n / (time.perf_counter() - t)

    mujoco.mj_resetData(scene.model, scene.data)
    idle = raw_rate()
    grasp_trial(scene, 0, grasp)  # now the box hangs in the closed hand: finger and table contacts
    raw = raw_rate()
    print(f"mj_step (same model): {idle:,.0f} steps/s at rest, {raw:,.0f} steps/s holding the box (the floor)")
    print(f"grasp trial: {trials:.2f} /s ({trial_steps:.0f} steps each; floor {raw / trial_steps:.2f} /s, "
          f"{trials * trial_steps / raw:.0%} of it)")
    print(f"pick-and-place: {places:.2f} /s ({place_steps:.0f} steps each; floor {raw / place_steps:.2f} /s, "
          f"{places * place_steps / raw:.0%} of it)")


if __name__ == "__main__":
    main()
