"""`bopask simulate grasps|predictions`: execute grasps, paths and a model's answers in MuJoCo."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import typer

from bopask.app import app, emit_json
from bopask.sim.config import ArmKind

simulate_app = typer.Typer(help="Execute grasps, pick-and-place paths and model answers in MuJoCo physics.",
                           no_args_is_help=True)
app.add_typer(simulate_app, name="simulate")


@dataclass(frozen=True)
class SimulateGraspsConfig:
    root: Path  # BOP dataset root
    split: str = "test"
    out: Path | None = None  # writes objects.jsonl (one trial record per object) and summary.json
    max_objects: int | None = None  # stop after this many objects (whole layouts are kept)
    seed: int = 0  # the baseline's random candidates
    json: bool = False
    arm: ArmKind = "none"  # none: floating hand; mink: a Panda arm driven by IK (komo: by KOMO, needs robotic)
    progress: bool = True  # progress on stderr, per scene


def simulate_grasps(cfg: SimulateGraspsConfig) -> dict:
    """SPEC figures over the split: top-1, top-5 and random-antipodal-baseline grasp success rates, and
    the arm's reachability (see `bopask.sim.evaluate.summarize`)."""
    from bopask.io.bop import BopDataset
    from bopask.progress import Progress
    from bopask.sim.config import SimConfig
    from bopask.sim.evaluate import dataset_layouts, layout_outcomes, summarize

    check_arm(cfg.arm)
    outcomes = []
    ds = BopDataset(cfg.root)
    n_scenes = len(ds.scene_ids(cfg.split)) if cfg.split in ds.splits() else None  # a bad split: raised below
    with Progress(n_scenes, "simulate grasps", "scene", enabled=cfg.progress) as bar:
        for k, layout in enumerate(dataset_layouts(cfg.root, cfg.split, cfg.seed)):
            if cfg.max_objects is not None and len(outcomes) >= cfg.max_objects:
                break
            outcomes += layout_outcomes(layout, SimConfig(arm=cfg.arm), seed=cfg.seed + k)
            bar.update()
    res = summarize(outcomes)
    if cfg.out is not None:
        cfg.out.mkdir(parents=True, exist_ok=True)
        (cfg.out / "objects.jsonl").write_text("".join(json.dumps(o.to_json()) + "\n" for o in outcomes))
        (cfg.out / "summary.json").write_text(json.dumps(res | {"config": _config_json(cfg)}, indent=1) + "\n")
    return res


ARM_HELP = "none: the floating Franka hand; mink|komo: the hand on a Panda arm, joint paths by IK (mink) or KOMO (needs pybullet; komo: robotic)"


def check_arm(arm: ArmKind) -> None:
    """InputError unless the --arm choice is known and usable here (before any work is done)."""
    from bopask.sim.arm import require_arm

    if arm != "none":
        require_arm(arm)


def _config_json(cfg: object) -> dict:
    return {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(cfg).items()}


@simulate_app.command("grasps")
def grasps_command(root: Path = typer.Argument(..., help="BOP dataset root (holds models/ and the split)"),
                   split: str = typer.Option("test", "--split", help="split folder"),
                   out: Path | None = typer.Option(None, "--out", help="folder for objects.jsonl and summary.json"),
                   max_objects: int | None = typer.Option(None, "--max-objects", help="stop after about this many"),
                   seed: int = typer.Option(0, "--seed", help="seed of the baseline's random grasps"),
                   json_out: bool = typer.Option(False, "--json", help="print one JSON object"),
                   arm: str = typer.Option("none", "--arm", help=ARM_HELP)) -> None:
    """Try the planner's grasps on every object in MuJoCo: top-1, top-5 and a random antipodal baseline."""
    cfg = SimulateGraspsConfig(root, split, out, max_objects, seed, json_out, arm)
    res = simulate_grasps(cfg)
    if cfg.json:
        emit_json(res)
        return
    typer.echo(f"{res['objects']} objects: top-1 {res['top1_success_rate']:.1%}, top-5 {res['top5_success_rate']:.1%}, "
               f"random antipodal {res['baseline_success_rate']:.1%}")
    if cfg.arm != "none":
        typer.echo(f"arm: top-1 grasp unreachable on {res['unreachable']}; over the {res['reachable_objects']} "
                   f"reachable, top-1 {res['top1_success_rate_reachable']:.1%}, "
                   f"top-5 {res['top5_success_rate_reachable']:.1%}")


@dataclass(frozen=True)
class SimulatePredictionsConfig:
    out: Path  # a dataset written by `generate`
    predictions: Path  # JSONL {"id", "prediction"}
    bop_root: Path | None = None  # default: the manifest's source.root
    reference: bool = False  # also execute each record's own target (the planned grasp or path)
    json: bool = False
    arm: ArmKind = "none"  # as SimulateGraspsConfig.arm
    per_sample: Path | None = None  # JSONL, one line per executed record: id, type, lifted 3D answer, outcome, reason
    progress: bool = False  # progress bar on stderr


def simulate_predictions(cfg: SimulatePredictionsConfig) -> dict:
    """Robot success rate of a model's grasp and trajectory answers, lifted to 3D and run in MuJoCo on
    the scenes the questions were asked on; per-record outcomes in cfg.per_sample when given."""
    from bopask.errors import InputError
    from bopask.score.run import ScoreConfig, score
    from bopask.sim.answers import EXECUTED_TYPES, execute_answers, read_jsonl, summarize_answers
    from bopask.sim.config import SimConfig

    check_arm(cfg.arm)
    if cfg.per_sample is not None and cfg.per_sample.resolve() == cfg.predictions.resolve():
        raise InputError("--per-sample would overwrite the predictions it executes; give another file", cfg.per_sample)
    answers = {str(p.get("id")): p.get("prediction") for p in read_jsonl(cfg.predictions) if isinstance(p, dict)}
    outcomes = execute_answers(cfg.out, answers, cfg.bop_root, SimConfig(arm=cfg.arm), reference=cfg.reference,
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


@simulate_app.command("predictions")
def predictions_command(out: Path = typer.Argument(..., help="dataset folder written by `bopask generate`"),
                        predictions: Path = typer.Option(..., "--predictions", help="JSONL of {id, prediction}"),
                        bop_root: Path | None = typer.Option(None, "--bop-root", help="source BOP root"),
                        reference: bool = typer.Option(False, "--reference",
                                                       help="also execute the planned targets, for comparison"),
                        json_out: bool = typer.Option(False, "--json", help="print one JSON object"),
                        arm: str = typer.Option("none", "--arm", help=ARM_HELP),
                        per_sample: Path | None = typer.Option(None, "--per-sample",
                                                               help="JSONL of each record's lifted answer and outcome")
                        ) -> None:
    """Lift a model's grasp and trajectory answers to 3D and execute them in MuJoCo."""
    cfg = SimulatePredictionsConfig(out, predictions, bop_root, reference, json_out, arm, per_sample, not json_out)
    res = simulate_predictions(cfg)
    if cfg.json:
        emit_json(res)
        return
    typer.echo(f"{res['records']} answers executed: robot success {res['robot_success_rate']:.1%}")
    for t in ("grasp", "trajectory"):
        r = res[t]
        planned = f", planned {r['planned_success_rate']:.1%}" if "planned_success_rate" in r else ""
        s2d = ", ".join(f"{k} {v:.2f}" for k, v in r.get("scores_2d", {}).items() if isinstance(v, float))
        typer.echo(f"  {t}: {r['n']} answers, {r['invalid']} not liftable, success {r['success_rate']:.1%}{planned}"
                   + (f"; 2D: {s2d}" if s2d else ""))


@dataclass(frozen=True)
class SimulateShoppingConfig:
    seed: int = 0  # items, shelves (and episode e uses seed + e)
    items: int = 3  # 1–4: a bottle, a flat item, another, a second bottle
    episodes: int = 1
    json: bool = False
    arm: ArmKind = "none"  # as SimulateGraspsConfig.arm


def simulate_shopping(cfg: SimulateShoppingConfig) -> dict:
    """Pick-and-place success of the shopping scenario: shelves → basket → goal area, per item."""
    from bopask.errors import InputError
    from bopask.sim.config import SimConfig
    from bopask.sim.shopping import run_shopping, summarize_shopping

    if not 1 <= cfg.items <= 4:
        raise InputError(f"--items must be 1–4, got {cfg.items}")
    if cfg.episodes < 1:
        raise InputError(f"--episodes must be at least 1, got {cfg.episodes}")
    check_arm(cfg.arm)
    from bopask.progress import Progress

    outcomes = []
    with Progress(cfg.episodes, "simulate shopping", "episode") as bar:
        for e in range(cfg.episodes):
            outcomes += run_shopping(cfg.seed + e, cfg.items, SimConfig(arm=cfg.arm))
            bar.update()
    return summarize_shopping(outcomes) | {"episodes": cfg.episodes, "seed": cfg.seed}


@simulate_app.command("shopping")
def shopping_command(seed: int = typer.Option(0, "--seed", help="seed of the items and their shelves"),
                     items: int = typer.Option(3, "--items", help="items per episode (1–4)"),
                     episodes: int = typer.Option(1, "--episodes", help="episodes, seeds seed, seed + 1, ..."),
                     json_out: bool = typer.Option(False, "--json", help="print one JSON object"),
                     arm: str = typer.Option("none", "--arm", help=ARM_HELP)) -> None:
    """The shopping robot: grocery items from shelves into a basket, then to a goal area, in MuJoCo."""
    res = simulate_shopping(SimulateShoppingConfig(seed, items, episodes, json_out, arm))
    if json_out:
        emit_json(res)
        return
    typer.echo(f"{res['items']} items: basket {res['basket_rate']:.1%}, goal {res['goal_rate']:.1%}, "
               f"success {res['success_rate']:.1%}")
