"""`bopask demo`: the whole pipeline on a built-in synthetic scene, ending with the HTML report."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bopask.app import app, config_command
from bopask.viz.demo import DemoConfig


def _run(cfg: DemoConfig) -> dict[str, Any]:
    from bopask.score.run import ScoreConfig, score
    from bopask.viz.demo import demo

    paths = demo(cfg)
    return {"paths": paths, "score": score(ScoreConfig(paths["predictions"], paths["question-answer dataset"]))}


def _show(res: dict[str, Any], _cfg: DemoConfig) -> None:
    from rich.console import Console

    from bopask.predict.baseline import BaselineConfig
    from bopask.score.table import print_table
    from bopask.viz.demo import next_steps

    paths: dict[str, Path] = res["paths"]
    con = Console()
    con.print(f"The answers scored below are a noisy-oracle baseline (the labels with {BaselineConfig.noise_px:g} px "
              f"of noise per axis, {BaselineConfig.flip:.0%} of yes/no flipped), not a model: they show how the "
              "metrics read.")
    print_table(res["score"])
    for what, p in paths.items():
        con.print(f"[bold]{what}[/bold]: {p}")
    con.print("[bold]Next steps[/bold]")
    for step in next_steps(paths):
        con.print(f"  - {step}")


config_command(app, "demo", DemoConfig, _run, _show, json_help=None,
               help="Run the whole pipeline on a built-in synthetic scene and print where the results are.")
