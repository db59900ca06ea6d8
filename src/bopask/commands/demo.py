"""`bopask demo`: the whole pipeline on a built-in synthetic scene, ending with the HTML report."""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import typer

from bopask.app import app


@dataclass(frozen=True)
class DemoConfig:
    """out: folder for everything the demo writes (replaced when it holds an earlier demo)."""

    out: Path = Path("out/demo")
    seed: int = 1
    scenes: int = 1
    frames: int = 3
    objects: int = 6
    workers: int = 1


def demo(cfg: DemoConfig) -> dict[str, Path]:
    """synth → generate → a noisy-oracle baseline → report (scored by the caller). Returns the paths written."""
    from bopask.predict.baseline import BaselineConfig, baseline
    from bopask.qa.config import GenerateConfig
    from bopask.qa.generate import generate
    from bopask.synth import SynthConfig, synth
    from bopask.viz.report import ReportConfig, write_report

    out = Path(cfg.out)
    if (out / "demo.done").is_file():
        shutil.rmtree(out)
    data = synth(SynthConfig(out=out / "synth", scenes=cfg.scenes, frames=cfg.frames, objects=cfg.objects,
                             seed=cfg.seed, depth_noise_m=0.001))
    qa = out / "dataset"
    generate(GenerateConfig(root=data, split="test", out=qa, seed=cfg.seed, dataset_name="synth", workers=cfg.workers))
    preds = out / "predictions_noisy_oracle.jsonl"
    baseline(BaselineConfig(qa=qa, kind="noisy-oracle", out=preds, seed=cfg.seed))
    report = write_report(ReportConfig(out=qa, predictions=preds, seed=cfg.seed))
    (out / "demo.done").write_text("ok\n")
    return {"synthetic dataset": data, "question-answer dataset": qa, "predictions": preds, "report": report}


def next_steps(paths: dict[str, Path]) -> list[str]:
    """What to do after the demo: open the report, then run on a BOP dataset or a capture of one's own."""
    qa = paths["question-answer dataset"]
    return [f"open the report: {paths['report']}",
            "your BOP dataset: bopask info ROOT; bopask generate ROOT --split test --out OUT",
            "your RGB-D capture (docs/capture.md): bopask ask CAPTURE",
            f"a model: bopask predict {qa} --endpoint URL --model NAME; then bopask score",
            "formats, record fields and metrics: docs/"]


@app.command("demo")
def demo_cmd(out: Path = typer.Option(Path("out/demo"), help="folder for the demo's outputs"),
             seed: int = typer.Option(1, help="seed of the synthetic scene and the dataset")) -> None:
    """Run the whole pipeline on a built-in synthetic scene and print where the results are."""
    from rich.console import Console

    from bopask.predict.baseline import BaselineConfig
    from bopask.score.run import ScoreConfig, score
    from bopask.score.table import print_table

    paths = demo(DemoConfig(out=out, seed=seed))
    con = Console()
    con.print(f"The answers scored below are a noisy-oracle baseline (the labels with {BaselineConfig.noise_px:g} px "
              f"of noise per axis, {BaselineConfig.flip:.0%} of yes/no flipped), not a model: they show how the "
              "metrics read.")
    print_table(score(ScoreConfig(paths["predictions"], paths["question-answer dataset"])))
    for what, p in paths.items():
        con.print(f"[bold]{what}[/bold]: {p}")
    con.print("[bold]Next steps[/bold]")
    for step in next_steps(paths):
        con.print(f"  - {step}")
