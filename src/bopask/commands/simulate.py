"""`bopask simulate grasps|predictions|shopping`: execute grasps, paths and a model's answers in MuJoCo."""

from __future__ import annotations

from typing import Any

import typer

from bopask.app import app, config_command
from bopask.sim.run_config import SimulateGraspsConfig, SimulatePredictionsConfig, SimulateShoppingConfig

simulate_app = typer.Typer(help="Execute grasps, pick-and-place paths and model answers in MuJoCo physics.",
                           no_args_is_help=True)
app.add_typer(simulate_app, name="simulate")


def _show_grasps(res: dict[str, Any], cfg: SimulateGraspsConfig) -> None:
    typer.echo(f"{res['objects']} objects: top-1 {res['top1_success_rate']:.1%}, top-5 {res['top5_success_rate']:.1%}, "
               f"random antipodal {res['baseline_success_rate']:.1%}")
    if cfg.arm != "none":
        typer.echo(f"arm: top-1 grasp unreachable on {res['unreachable']}; over the {res['reachable_objects']} "
                   f"reachable, top-1 {res['top1_success_rate_reachable']:.1%}, "
                   f"top-5 {res['top5_success_rate_reachable']:.1%}")


def _show_predictions(res: dict[str, Any], _cfg: object) -> None:
    typer.echo(f"{res['records']} answers executed: robot success {res['robot_success_rate']:.1%}")
    for t in ("grasp", "trajectory"):
        r = res[t]
        planned = f", planned {r['planned_success_rate']:.1%}" if "planned_success_rate" in r else ""
        s2d = ", ".join(f"{k} {v:.2f}" for k, v in r.get("scores_2d", {}).items() if isinstance(v, float))
        typer.echo(f"  {t}: {r['n']} answers, {r['invalid']} not liftable, success {r['success_rate']:.1%}{planned}"
                   + (f"; 2D: {s2d}" if s2d else ""))


def _show_shopping(res: dict[str, Any], _cfg: object) -> None:
    typer.echo(f"{res['items']} items: basket {res['basket_rate']:.1%}, goal {res['goal_rate']:.1%}, "
               f"success {res['success_rate']:.1%}")


config_command(simulate_app, "grasps", SimulateGraspsConfig, "bopask.sim.run:simulate_grasps", _show_grasps,
               help="Try the planner's grasps on every object in MuJoCo: top-1, top-5 and a random antipodal baseline.")
config_command(simulate_app, "predictions", SimulatePredictionsConfig, "bopask.sim.run:simulate_predictions", _show_predictions,
               help="Lift a model's grasp and trajectory answers to 3D and execute them in MuJoCo.")
config_command(simulate_app, "shopping", SimulateShoppingConfig, "bopask.sim.run:simulate_shopping", _show_shopping,
               help="The shopping robot: grocery items from shelves into a basket, then to a goal area, in MuJoCo.")
