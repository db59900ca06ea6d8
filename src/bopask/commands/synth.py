"""`bopask synth OUT`: procedural table-top scenes in BOP format (the built-in data of the demo and tests)."""

from __future__ import annotations

from pathlib import Path

import typer

from bopask.app import app, emit_json


@app.command()
def synth(out: Path = typer.Argument(..., help="output folder (the BOP dataset root)"),
          scenes: int = typer.Option(2, "--scenes", help="number of scenes (object arrangements)"),
          frames: int = typer.Option(3, "--frames", help="camera views per scene"),
          objects: int = typer.Option(6, "--objects", help="object instances per scene"),
          seed: int = typer.Option(0, "--seed", help="random seed: the same seed writes the same bytes"),
          width: int = typer.Option(640, "--width", help="image width [px]"),
          height: int = typer.Option(480, "--height", help="image height [px]"),
          noise_mm: float = typer.Option(0.0, "--noise-mm", help="σ of Gaussian depth noise [mm]"),
          split: str = typer.Option("test", "--split", help="split folder name"),
          clutter: float = typer.Option(0.5, "--clutter", help="fraction of scenes packed tightly (0–1)"),
          json: bool = typer.Option(False, "--json", help="print one JSON object")) -> None:
    """Write synthetic grocery scenes on a table: models, RGB, depth, masks and BOP ground truth."""
    from bopask.synth import SynthConfig
    from bopask.synth import synth as run

    cfg = SynthConfig(out, scenes, frames, objects, seed, width, height, noise_mm * 1e-3, split, clutter=clutter)
    root = run(cfg)
    if json:
        emit_json({"root": str(root), "split": cfg.split, "scenes": cfg.scenes, "frames": cfg.frames,
                   "objects": cfg.objects, "seed": cfg.seed})
    else:
        typer.echo(f"wrote {cfg.scenes} scenes x {cfg.frames} frames x {cfg.objects} objects to {root}")
