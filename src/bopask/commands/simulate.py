"""`bopask simulate grasps|predictions`: execute grasps, paths and a model's answers in MuJoCo."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import typer

from bopask.app import app, emit_json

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


def simulate_grasps(cfg: SimulateGraspsConfig) -> dict:
    """SPEC figures over the split: top-1, top-5 and random-antipodal-baseline grasp success rates."""
    from bopask.sim.config import SimConfig
    from bopask.sim.evaluate import dataset_layouts, layout_outcomes, summarize

    outcomes = []
    for k, layout in enumerate(dataset_layouts(cfg.root, cfg.split, cfg.seed)):
        if cfg.max_objects is not None and len(outcomes) >= cfg.max_objects:
            break
        outcomes += layout_outcomes(layout, SimConfig(), seed=cfg.seed + k)
    res = summarize(outcomes)
    if cfg.out is not None:
        cfg.out.mkdir(parents=True, exist_ok=True)
        (cfg.out / "objects.jsonl").write_text("".join(json.dumps(o.to_json()) + "\n" for o in outcomes))
        (cfg.out / "summary.json").write_text(json.dumps(res | {"config": _config_json(cfg)}, indent=1) + "\n")
    return res


def _config_json(cfg: object) -> dict:
    return {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(cfg).items()}


@simulate_app.command("grasps")
def grasps_command(root: Path = typer.Argument(..., help="BOP dataset root (holds models/ and the split)"),
                   split: str = typer.Option("test", "--split", help="split folder"),
                   out: Path | None = typer.Option(None, "--out", help="folder for objects.jsonl and summary.json"),
                   max_objects: int | None = typer.Option(None, "--max-objects", help="stop after about this many"),
                   seed: int = typer.Option(0, "--seed", help="seed of the baseline's random grasps"),
                   json_out: bool = typer.Option(False, "--json", help="print one JSON object")) -> None:
    """Try the planner's grasps on every object in MuJoCo: top-1, top-5 and a random antipodal baseline."""
    cfg = SimulateGraspsConfig(root, split, out, max_objects, seed, json_out)
    res = simulate_grasps(cfg)
    if cfg.json:
        emit_json(res)
        return
    typer.echo(f"{res['objects']} objects: top-1 {res['top1_success_rate']:.1%}, top-5 {res['top5_success_rate']:.1%}, "
               f"random antipodal {res['baseline_success_rate']:.1%}")


@dataclass(frozen=True)
class SimulatePredictionsConfig:
    out: Path  # a dataset written by `generate`
    predictions: Path  # JSONL {"id", "prediction"}
    bop_root: Path | None = None  # default: the manifest's source.root
    json: bool = False


def simulate_predictions(cfg: SimulatePredictionsConfig) -> dict:
    """Robot success rate of a model's grasp and trajectory answers, lifted to 3D and run in MuJoCo."""
    from bopask.sim.answers import execute_answers, read_jsonl, summarize_answers

    answers = {str(p.get("id")): p.get("prediction") for p in read_jsonl(cfg.predictions) if isinstance(p, dict)}
    return summarize_answers(execute_answers(cfg.out, answers, cfg.bop_root))


@simulate_app.command("predictions")
def predictions_command(out: Path = typer.Argument(..., help="dataset folder written by `bopask generate`"),
                        predictions: Path = typer.Option(..., "--predictions", help="JSONL of {id, prediction}"),
                        bop_root: Path | None = typer.Option(None, "--bop-root", help="source BOP root"),
                        json_out: bool = typer.Option(False, "--json", help="print one JSON object")) -> None:
    """Lift a model's grasp and trajectory answers to 3D and execute them in MuJoCo."""
    cfg = SimulatePredictionsConfig(out, predictions, bop_root, json_out)
    res = simulate_predictions(cfg)
    if cfg.json:
        emit_json(res)
        return
    typer.echo(f"{res['records']} answers executed: robot success {res['robot_success_rate']:.1%}")
