"""The typer application that every command module in `bopask.commands` registers on."""

from __future__ import annotations

import json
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


def emit_json(obj: Any) -> None:
    """Print one JSON object on stdout (and nothing else), as `--json` promises."""
    sys.stdout.write(json.dumps(obj, sort_keys=False) + "\n")
    sys.stdout.flush()
