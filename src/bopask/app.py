"""The typer application that every command module in `bopask.commands` registers on."""

from __future__ import annotations

import json
import math
import sys
from typing import Any

import typer

app = typer.Typer(
    name="bopask",
    help="Robot-ready spatial reasoning from BOP scenes and RGB-D captures.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.callback()
def _root() -> None:
    """Robot-ready spatial reasoning from BOP scenes and RGB-D captures."""


def finite_json(obj: Any) -> Any:
    """`obj` with every NaN or ±inf float (e.g. the pixel of a point behind the camera) replaced by None,
    through dicts, lists and tuples; other values are returned as they are."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite_json(v) for v in obj]
    return obj


def emit_json(obj: Any) -> None:
    """Print one JSON object on stdout (and nothing else), as `--json` promises: non-finite numbers become
    null, since `NaN` and `Infinity` are not JSON."""
    sys.stdout.write(json.dumps(finite_json(obj), sort_keys=False, allow_nan=False) + "\n")
    sys.stdout.flush()
