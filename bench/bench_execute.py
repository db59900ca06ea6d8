"""Executable labels: the dataset's own grasp and trajectory answers lifted from their 2D points and run in
MuJoCo (executed GT), beside the planned targets they were projected from and `simulate grasps` top-1,
before and after `bopask verify`; and the trials per second. Synthetic scenes (`bopask synth`, 2 scenes,
3 frames, 6 objects, seed 1); the LM-O sample too when ../shared/data/lmo is there and BENCH_LMO=1.

Measured on the LM-O sample (12 frames, 47 grasp and 23 trajectory records, seed 0): executed GT
trajectories 0% (planned 0%) when the carried object was released over the goal object's top, 61% (planned
65%) with the set-down at a stable spot (`bopask.sim.place.set_down_xy`).
Trajectories 91% (21 of 23; planned 91%) once the planner kept the carried object's whole box clear and the
floating hand chose grasp and spot by dry runs (`bopask.sim.place.plan_carry`: clear approach, a grasp that
holds through a trial, a clear set-down where the object stands); synthetic 92% (11 of 12). Executed GT
grasps on LM-O 77% (planned 81%, n=47) → 92% (94%) with grasps executed on the object where it settled
(`sim.trial.rested_grasp`; the annotated poses sink into or float above the table by up to 2 cm) → 96% (93%,
n=46) asking only grasps whose whole-pixel points lift back (`grasp.lift.lifts_back`) → 100% (100%, n=45)
ranking a short lever of the weight about the closing axis higher (`grasp.api.balance_preference`);
synthetic 100% (100%, n=24). Measured on a machine shared by ~7 jobs (load ~20 on 2 cores): a trajectory
then took ~80 s of wall time (about 5 s of simulation and up to five grasp trials), so trials per second
are not comparable across runs."""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

LMO = Path(__file__).resolve().parents[2] / "shared" / "data" / "lmo"


def _executed(out: Path) -> tuple[dict, float, int]:
    """simulate predictions of the oracle answers with the planned reference: (summary, seconds, trials)."""
    from bopask.answers.records import iter_records
    from bopask.predict.baseline import baseline_predictions
    from bopask.sim.answers import execute_answers, summarize_answers

    records = list(iter_records(out, ("grasp", "trajectory")))
    answers = {p["id"]: p["prediction"] for p in baseline_predictions(records, "oracle")}
    t0 = time.perf_counter()
    outcomes = execute_answers(out, answers, reference=True)
    return summarize_answers(outcomes), time.perf_counter() - t0, 2 * len(outcomes)


def _line(name: str, res: dict, secs: float, trials: int) -> str:
    g, p = res["grasp"], res["trajectory"]
    return (f"{name}: executed GT grasp {g['success_rate']:.1%} (planned {g['planned_success_rate']:.1%}, n={g['n']}), "
            f"trajectory {p['success_rate']:.1%} (planned {p['planned_success_rate']:.1%}, n={p['n']}); "
            f"{trials / secs:.2f} trials/s")


def _dataset(name: str, root: Path, tmp: Path, frames: tuple[int, ...] | None = None) -> None:
    from bopask.qa.config import GenerateConfig
    from bopask.qa.generate import generate
    from bopask.sim.run import simulate_grasps
    from bopask.sim.run_config import SimulateGraspsConfig
    from bopask.sim.verify import verify_dataset

    out = tmp / name
    generate(GenerateConfig(root=root, out=out, frames=frames, types=("grasp", "trajectory"), progress=False))
    res, secs, trials = _executed(out)
    print(_line(f"{name} as generated", res, secs, trials), flush=True)
    t0 = time.perf_counter()
    v = verify_dataset(out)
    print(f"{name} verify: {v['checked']} checked, dropped {v['dropped']} ({v['dropped_share']:.1%}): grasp "
          f"{v['grasp']['dropped_share']:.1%}, trajectory {v['trajectory']['dropped_share']:.1%}; "
          f"{2 * v['checked'] / (time.perf_counter() - t0):.2f} trials/s", flush=True)
    res, secs, trials = _executed(out)
    print(_line(f"{name} verified", res, secs, trials), flush=True)
    t0 = time.perf_counter()
    g = simulate_grasps(SimulateGraspsConfig(root))
    print(f"{name} simulate grasps: top-1 {g['top1_success_rate']:.1%}, top-5 {g['top5_success_rate']:.1%} over "
          f"{g['objects']} objects; top-1 {g['top1_success_rate_graspable']:.1%} over the {g['graspable_objects']} "
          f"with an antipodal candidate ({time.perf_counter() - t0:.0f} s)", flush=True)


def main() -> None:
    from bopask.synth import SynthConfig, synth

    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        synth(SynthConfig(out=tmp / "synth", scenes=2, frames=3, objects=6, seed=1))
        _dataset("synthetic", tmp / "synth", tmp)
        if os.environ.get("BENCH_LMO") == "1" and (LMO / "models").is_dir():
            _dataset("lmo", LMO, tmp)


if __name__ == "__main__":
    main()
