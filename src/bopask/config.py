"""Config fields that are also command-line parameters: a command's options are declared once, on its
config dataclass (type, default, help with units), and `bopask.app.config_command` builds the typer
command from them. A boolean option whose flag starts with `--no-` (`progress: bool = option(True, ...,
flag="--no-progress")`) is a switch that sets the field to False. A command's display options (what is
printed, not what is computed: `score --published`) are fields of a second, small dataclass.

    @dataclass(frozen=True)
    class PredictConfig:
        qa: Path = argument("dataset written by `bopask generate`")
        timeout_s: float = option(120.0, "time allowed per request [s]", flag="--timeout")
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import MISSING, field
from typing import Any


def argument(help: str, default: Any = MISSING) -> Any:
    """A positional parameter (shown as its name in capitals: `QA`, `ROOT`), required on the command line;
    `default` serves Python callers only."""
    kw: dict[str, Any] = {} if default is MISSING else {"default": default}
    return field(**kw, metadata={"help": help, "argument": True})


def option(default: Any = MISSING, help: str = "", *, flag: str | None = None, envvar: str | None = None,
           parse: Callable[[str], Any] | None = None, scale: float | None = None, required: bool = False) -> Any:
    """An option `--name` (or `flag`); no default makes it required. `parse` turns the text typed on the
    command line into the field's value (e.g. "pose,grasp" → ("pose", "grasp")); the option is then text.
    `scale`: the field holds the typed number times this (`--noise-mm` → `depth_noise_m`: 1e-3).
    `required`: the command line must give it, though Python callers have the default."""
    assert help, "every option has help text"
    negate = default is True and flag is not None and flag.startswith("--no-")
    kw: dict[str, Any] = {} if default is MISSING else {"default": default}
    return field(**kw, metadata={"help": help, "flag": flag, "envvar": envvar, "parse": parse, "negate": negate,
                                         "scale": scale, "required": required})


def comma_list(text: str) -> tuple[str, ...]:
    """'pose, grasp' → ('pose', 'grasp'); '' → ()."""
    return tuple(t.strip() for t in text.split(",") if t.strip())


def text_or_none(text: str) -> str | None:
    """'' → None (the option left empty: the field's own default meaning, e.g. "the folder's name")."""
    return text or None
