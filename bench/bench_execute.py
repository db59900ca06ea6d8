"""Executable labels: the dataset's own grasp and trajectory answers lifted from their 2D points and run in
MuJoCo (executed GT), beside the planned targets they were projected from and `simulate grasps` top-1,
before `bopask verify` (its verdicts: each record's planned target and its answer as written, executed) and
after it (the kept records' oracle answers, as `simulate predictions --reference` runs them); the share
verification dropped; and the trials per second. Synthetic scenes (`bopask synth`, 2 scenes, 3 frames,
6 objects, seed 1) and every frame of the LM-O sample when ../shared/data/lmo is there; BENCH_LMO_FRAMES=3,58
asks a subset of its frames (a shorter run), BENCH_LMO=0 none.

Measured on main 9ee0f75 (machine shared by ~7 jobs, load 12–17 on 2 cores; trials/s not comparable across
runs), this bench end to end on the synthetic scenes (13 min 18 s wall): as generated, executed GT grasps
100% (planned 100%, n=24), trajectories 91.7% (planned 91.7%, n=12); verify dropped 1 of 36 (2.8%: grasp 0%,
trajectory 8.3%, a tall box that swings 30° in every grasp the sampler has and knocks its neighbour);
verified, 100% (n=24) and 100% (n=11); 0.22–0.24 trials/s; `simulate grasps` top-1 75.0%, top-5 75.0% of
12 objects, top-1 90.0% of the 10 with an antipodal candidate (81 s). The LM-O part, by the CLI steps it runs
(`generate` 3 min 22 s, `verify` 43 min, 0.05 trials/s): executed GT grasps 100% (planned 100%, n=45),
trajectories 95.7% (planned 95.7%, n=23; frame 499's second set down beside the duck knocked the driller over:
spots were ranked by the tallest box over the path's end, the driller's, not the goal's); verify dropped
1 of 68 (1.5%); verified (`simulate predictions --reference`, 51 min), 100% (n=45) and 100% (n=22).
With the set-down spots ranked by the goal object (`plan_carry(..., goal_index)`, commit 482a3e2), `verify
--mark` on the same LM-O records (34 min): grasps 45 of 45, trajectories 23 of 23 (planned 23), every frame
at 100%, 0 dropped (0.0%); synthetic unchanged (24 of 24, 11 of 12; 1 of 36 dropped, 2.8%). Not re-run here
after that change: the LM-O `simulate grasps` line and this bench's LM-O part in one process.
History (before 9ee0f75): LM-O trajectories 0% with the carried object released over the goal's top, 61% set
down at a stable spot (`bopask.sim.place.set_down_xy`), 91% (21 of 23) once the planner kept the carried
object's whole box clear and the floating hand chose grasp and spot by dry runs (`plan_carry`); grasps 77%
(planned 81%, n=47) → 92% executed on the object where it settled (`sim.trial.rested_grasp`) → 96% asking
only grasps whose whole-pixel points lift back (`grasp.lift.lifts_back`) → 100% (n=45) ranking short levers
higher (`grasp.api.balance_preference`).
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from bench import SHARED_DATA

LMO = SHARED_DATA / "lmo"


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


def _rates(block: dict) -> tuple[float, float]:
    """(answer, planned) success rates of one verified type."""
    n = block["checked"] or 1
    return 1 - block["answer_failed"] / n, 1 - block["planned_failed"] / n


def _dataset(name: str, root: Path, tmp: Path, frames: tuple[int, ...] | None = None) -> None:
    from bopask.qa.config import GenerateConfig
    from bopask.qa.generate import generate
    from bopask.sim.run import simulate_grasps
    from bopask.sim.run_config import SimulateGraspsConfig
    from bopask.sim.verify import verify_dataset

    out = tmp / name
    generate(GenerateConfig(root=root, out=out, frames=frames, types=("grasp", "trajectory"), progress=False))
    t0 = time.perf_counter()
    v = verify_dataset(out)
    secs = time.perf_counter() - t0
    (ga, gp), (pa, pp) = _rates(v["grasp"]), _rates(v["trajectory"])
    print(f"{name} as generated (verify): executed GT grasp {ga:.1%} (planned {gp:.1%}, n={v['grasp']['checked']}), "
          f"trajectory {pa:.1%} (planned {pp:.1%}, n={v['trajectory']['checked']}); dropped {v['dropped']} "
          f"({v['dropped_share']:.1%}; grasp {v['grasp']['dropped_share']:.1%}, trajectory "
          f"{v['trajectory']['dropped_share']:.1%}); {2 * v['checked'] / secs:.2f} trials/s", flush=True)
    res, secs, trials = _executed(out)
    print(_line(f"{name} verified", res, secs, trials), flush=True)
    t0 = time.perf_counter()
    g = simulate_grasps(SimulateGraspsConfig(root, progress=False))
    print(f"{name} simulate grasps: top-1 {g['top1_success_rate']:.1%}, top-5 {g['top5_success_rate']:.1%} over "
          f"{g['objects']} objects; top-1 {g['top1_success_rate_graspable']:.1%} over the {g['graspable_objects']} "
          f"with an antipodal candidate ({time.perf_counter() - t0:.0f} s)", flush=True)


def main() -> None:
    from bopask.qa.config import parse_ids
    from bopask.synth import SynthConfig, synth

    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        synth(SynthConfig(out=tmp / "synth", scenes=2, frames=3, objects=6, seed=1))
        _dataset("synthetic", tmp / "synth", tmp)
        if os.environ.get("BENCH_LMO") != "0" and (LMO / "models").is_dir():
            _dataset("lmo", LMO, tmp, parse_ids(os.environ.get("BENCH_LMO_FRAMES", ""), "frames"))


if __name__ == "__main__":
    main()
