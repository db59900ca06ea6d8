"""The configs and functions behind `bopask simulate grasps|predictions|shopping`, `verify` and
`generate --verify-sim`: each command's options are declared once, on its config (validated in
`__post_init__`, so a Python caller gets the CLI's InputError). Light to import: MuJoCo is loaded by the
functions."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

from bopask.config import argument, option
from bopask.errors import InputError
from bopask.qa.config import GenerateConfig

ARM_HELP = ("none: the floating Franka hand; mink|komo: the hand on a Panda arm, joint paths by IK (mink) or KOMO "
            "(needs pybullet; komo: robotic)")


def check_arm(arm: str) -> None:
    """InputError unless the --arm choice is known and usable here (before any work is done)."""
    if arm != "none":
        from bopask.sim.arm import require_arm

        require_arm(arm)


def _config_json(cfg: object) -> dict:
    return {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(cfg).items()}


@dataclass(frozen=True)
class SimulateGraspsConfig:
    """What `bopask simulate grasps` tries: the planner's grasps on every object of a BOP split."""

    root: Path = argument("BOP dataset root (holds models/ and the split)")
    split: str = option("test", "split folder")
    # writes objects.jsonl (one trial record per object) and summary.json
    out: Path | None = option(None, "folder for objects.jsonl and summary.json")
    # whole layouts are kept
    max_objects: int | None = option(None, "stop after about this many")
    seed: int = option(0, "seed of the baseline's random grasps")
    # none: floating hand; mink: a Panda arm driven by IK (komo: by KOMO, needs robotic)
    arm: str = option("none", ARM_HELP)
    progress: bool = True  # progress on stderr, per scene

    def __post_init__(self) -> None:
        check_arm(self.arm)


def simulate_grasps(cfg: SimulateGraspsConfig) -> dict:
    """SPEC figures over the split: top-1, top-5 and random-antipodal-baseline grasp success rates, and
    the arm's reachability (see `bopask.sim.evaluate.summarize`)."""
    from bopask.io.bop import BopDataset
    from bopask.progress import Progress
    from bopask.sim.config import SimConfig
    from bopask.sim.evaluate import dataset_layouts, layout_outcomes, summarize

    outcomes = []
    ds = BopDataset(cfg.root)
    n_scenes = len(ds.scene_ids(cfg.split)) if cfg.split in ds.splits() else None  # a bad split: raised below
    with Progress(n_scenes, "simulate grasps", "scene", enabled=cfg.progress) as bar:
        for k, layout in enumerate(dataset_layouts(cfg.root, cfg.split, cfg.seed)):
            if cfg.max_objects is not None and len(outcomes) >= cfg.max_objects:
                break
            outcomes += layout_outcomes(layout, SimConfig(), seed=cfg.seed + k, arm=cfg.arm)
            bar.update()
    res = summarize(outcomes)
    if cfg.out is not None:
        cfg.out.mkdir(parents=True, exist_ok=True)
        (cfg.out / "objects.jsonl").write_text("".join(json.dumps(o.to_json()) + "\n" for o in outcomes))
        (cfg.out / "summary.json").write_text(json.dumps(res | {"config": _config_json(cfg)}, indent=1) + "\n")
    return res


@dataclass(frozen=True)
class SimulatePredictionsConfig:
    """What `bopask simulate predictions` executes: a model's grasp and trajectory answers on dataset `out`."""

    out: Path = argument("dataset folder written by `bopask generate`")
    predictions: Path = option(help="JSONL of {id, prediction}")
    bop_root: Path | None = option(None, "source BOP root")  # default: the manifest's source.root
    # also execute each record's own target (the planned grasp or path)
    reference: bool = option(False, "also execute the planned targets, for comparison")
    arm: str = option("none", ARM_HELP)
    # JSONL, one line per executed record: id, type, lifted 3D answer, outcome, reason
    per_sample: Path | None = option(None, "JSONL of each record's lifted answer and outcome")
    progress: bool = option(True, "no progress bar on stderr", flag="--no-progress")

    def __post_init__(self) -> None:
        if self.per_sample is not None and Path(self.per_sample).resolve() == Path(self.predictions).resolve():
            raise InputError("--per-sample would overwrite the predictions it executes; give another file",
                             self.per_sample)
        check_arm(self.arm)


def simulate_predictions(cfg: SimulatePredictionsConfig) -> dict:
    """Robot success rate of a model's grasp and trajectory answers, lifted to 3D and run in MuJoCo on
    the scenes the questions were asked on; per-record outcomes in cfg.per_sample when given."""
    from bopask.score.run import ScoreConfig, score
    from bopask.sim.answers import EXECUTED_TYPES, execute_answers, read_jsonl, summarize_answers

    answers = {str(p.get("id")): p.get("prediction") for p in read_jsonl(cfg.predictions) if isinstance(p, dict)}
    outcomes = execute_answers(cfg.out, answers, cfg.bop_root, reference=cfg.reference, arm=cfg.arm,
                               progress=cfg.progress)
    if cfg.per_sample is not None:
        cfg.per_sample.parent.mkdir(parents=True, exist_ok=True)
        cfg.per_sample.write_text("".join(json.dumps(o.to_json()) + "\n" for o in outcomes))
    res = summarize_answers(outcomes)
    # The same answers' 2D scores beside their executed outcomes (of the executed records only).
    scored = score(ScoreConfig(cfg.predictions, cfg.out))["types"]
    for t in EXECUTED_TYPES:
        if t in scored:
            res[t]["scores_2d"] = {k: v for k, v in scored[t].items() if k not in ("n", "invalid", "missing")}
    return res


@dataclass(frozen=True)
class SimulateShoppingConfig:
    """What `bopask simulate shopping` runs: episodes of the shopping scenario."""

    seed: int = option(0, "seed of the items and their shelves")  # episode e uses seed + e
    # 1–4: a bottle, a flat item, another, a second bottle
    items: int = option(3, "items per episode (1–4)")
    episodes: int = option(1, "episodes, seeds seed, seed + 1, ...")
    arm: str = option("none", ARM_HELP)

    def __post_init__(self) -> None:
        if not 1 <= self.items <= 4:
            raise InputError(f"--items must be 1–4, got {self.items}")
        if self.episodes < 1:
            raise InputError(f"--episodes must be at least 1, got {self.episodes}")
        check_arm(self.arm)


def simulate_shopping(cfg: SimulateShoppingConfig) -> dict:
    """Pick-and-place success of the shopping scenario: shelves → basket → goal area, per item."""
    from bopask.progress import Progress
    from bopask.sim.shopping import run_shopping, summarize_shopping

    outcomes = []
    with Progress(cfg.episodes, "simulate shopping", "episode") as bar:
        for e in range(cfg.episodes):
            outcomes += run_shopping(cfg.seed + e, cfg.items, arm=cfg.arm)
            bar.update()
    return summarize_shopping(outcomes) | {"episodes": cfg.episodes, "seed": cfg.seed}


@dataclass(frozen=True)
class VerifyConfig:
    """What `bopask verify` checks: dataset OUT (written by `generate`), its BOP source."""

    out: Path = argument("dataset folder written by `bopask generate`")
    bop_root: Path | None = option(None, "source BOP root")  # default: the manifest's source.root
    # keep every record, marked with target.executed, instead of dropping failures
    mark: bool = option(False, "keep failing records, marked in target.executed")
    progress: bool = option(True, "no progress bar on stderr", flag="--no-progress")


def verify(cfg: VerifyConfig) -> dict:
    """Execute each grasp and trajectory record's planned target and written answer on the scene it was
    asked on; drop (or mark) the records where either fails; the summary lands in OUT/manifest.json."""
    from bopask.sim.verify import verify_dataset

    return verify_dataset(cfg.out, cfg.bop_root, cfg.mark, cfg.progress)


def print_summary(res: dict) -> None:
    """One line per executed type: records checked, dropped, and why."""
    from rich.console import Console

    con = Console(stderr=True)
    for t in ("grasp", "trajectory"):
        r = res[t]
        why = ", ".join(f"{k} {n}" for k, n in r["reasons"].items())
        con.print(f"verify {t}: {r['checked']} checked, {r['dropped']} fail ({r['dropped_share']:.1%})"
                  + (f": {why}" if why else "") + ("; marked, kept" if res["mode"] == "mark" else "; dropped"))


@dataclass(frozen=True)
class VerifiedGenerateConfig:
    """What `bopask generate` does: write the dataset, then (verify_sim) keep only the grasp and trajectory
    records that execute, as `bopask verify` would."""

    generate: GenerateConfig = option(help="the dataset to write")
    verify_sim: bool = option(False, "then keep only grasp/trajectory records that execute (bopask verify)")


def generate_verified(cfg: VerifiedGenerateConfig) -> dict:
    """`qa.generate.generate`, then `verify` when asked; returns the manifest (with its `verification`)."""
    from bopask.qa.generate import generate
    from bopask.sim.answers import read_manifest

    m = generate(cfg.generate)
    if not cfg.verify_sim:
        return m
    verify(VerifyConfig(cfg.generate.out, progress=cfg.generate.progress))
    return read_manifest(cfg.generate.out)  # as verification rewrote it
