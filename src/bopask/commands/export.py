"""`bopask export OUT --format llava|sharegpt|hf [--coords DIALECT] [--style paper|list]`."""

from __future__ import annotations

from pathlib import Path

import typer

from bopask.app import app, emit_json


@app.command()
def export(out: Path = typer.Argument(..., help="folder written by `bopask generate`"),
           format: str = typer.Option("llava", "--format", help="llava | sharegpt | hf"),
           coords: str = typer.Option("", "--coords", help="pixel, normalized, per-mille, percent, or a -yx variant "
                                                           "(default: as generated)"),
           style: str = typer.Option("paper", "--style", help="paper (BOP-Ask Table 1) | list"),
           val_fraction: float = typer.Option(0.1, "--val-fraction", help="share of scenes in val"),
           seed: int = typer.Option(0, "--seed"),
           dest: Path = typer.Option(None, "--dest", help="output folder (default OUT/export/FORMAT)"),
           json: bool = typer.Option(False, "--json", help="print one JSON object")) -> None:
    """Export the dataset for LLaVA, ShareGPT/Qwen-VL or Hugging Face trainers, split by scene."""
    from bopask.export.export import ExportConfig
    from bopask.export.export import export as run

    info = run(ExportConfig(out, format, coords or None, style, val_fraction, seed, dest))  # type: ignore[arg-type]
    if json:
        emit_json(info)
        return
    import sys

    sys.stderr.write(f"wrote {info['format']} ({info['coords']}, {info['style']}): "
                     + ", ".join(f"{k} {n}" for k, n in info["counts"].items()) + "\n")
