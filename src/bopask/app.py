"""The typer application that every command module in `bopask.commands` registers on."""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import json
import math
import sys
import typing
from collections.abc import Callable
from typing import Any

import typer
from typer.core import TyperArgument, TyperCommand

from bopask import __version__

app = typer.Typer(
    name="bopask",
    help="Robot-ready spatial reasoning from BOP scenes and RGB-D captures.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain help: rich's panels tag every switch `<bool>` and cut lines at 80 columns
)


def _print_version(value: bool) -> None:
    if value:
        sys.stdout.write(f"bopask {__version__}\n")
        raise typer.Exit()


@app.callback()
def _root(version: bool = typer.Option(False, "--version", help="print the version and exit", is_eager=True,
                                       callback=_print_version)) -> None:
    """Robot-ready spatial reasoning from BOP scenes and RGB-D captures."""


class Command(TyperCommand):
    """A command whose arguments read as `ROOT`, `CAPTURE`, ... in its usage line and help."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        for p in self.params:
            if isinstance(p, TyperArgument) and p.metavar is None and p.name:
                p.metavar = p.name.upper()

    def collect_usage_pieces(self, ctx: typer.Context) -> list[str]:
        args = [p.metavar if p.required else f"[{p.metavar}]" for p in self.get_params(ctx)
                if isinstance(p, TyperArgument)]
        return [self.options_metavar, *args] if self.options_metavar else args


def use_command_class(cli: typer.Typer) -> None:
    """Build every command of `cli` and of its sub-apps (`simulate ...`) as a `Command`."""
    for info in cli.registered_commands:
        if info.cls in (None, TyperCommand):
            info.cls = Command
    for group in cli.registered_groups:
        if group.typer_instance is not None:
            use_command_class(group.typer_instance)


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


def _cli_fields(config_type: type) -> list[tuple[str, dataclasses.Field, Any]]:
    """(name, field, type) of every command-line parameter of a config dataclass, those of a nested
    config (a field whose type is a dataclass, e.g. `PredictConfig.client`) in its place."""
    hints = typing.get_type_hints(config_type)
    out: list[tuple[str, dataclasses.Field, Any]] = []
    for f in dataclasses.fields(config_type):
        if "help" not in f.metadata:  # fields without help are set from Python only
            continue
        if dataclasses.is_dataclass(hints[f.name]):
            out += _cli_fields(hints[f.name])
        else:
            out.append((f.name, f, hints[f.name]))
    return out


def _parameter(name: str, f: dataclasses.Field, annotation: Any) -> inspect.Parameter:
    """The typer parameter of one config field (bopask.config.argument / option)."""
    meta = f.metadata
    if meta.get("argument"):
        default = typer.Argument(..., help=meta["help"])
    else:
        value = ... if f.default is dataclasses.MISSING or meta.get("required") else f.default
        if typing.get_origin(annotation) is typing.Literal:  # the config checks the choice and says what is wrong
            annotation = str
        if meta.get("parse"):  # typed as text; None: the field's default
            annotation, value = (str | None), (... if value is ... else None)
        elif meta.get("negate"):  # `--no-progress`: a switch, off by default, that sets the field to False
            value = False
        elif meta.get("scale") and value is not ...:
            value = value / meta["scale"]
        decls = [meta["flag"] or "--" + name.replace("_", "-")]
        default = typer.Option(value, *decls, help=meta["help"], envvar=meta.get("envvar"))
    return inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=default, annotation=annotation)


def _build(config_type: type, values: dict[str, Any]) -> Any:
    """`config_type` from the command line's values (parsed where a field says how), nested configs first."""
    hints = typing.get_type_hints(config_type)
    kw: dict[str, Any] = {}
    for f in dataclasses.fields(config_type):
        if "help" in f.metadata and dataclasses.is_dataclass(hints[f.name]):
            kw[f.name] = _build(hints[f.name], values)
        elif f.name in values:
            parse = f.metadata.get("parse")
            if f.metadata.get("negate"):
                kw[f.name] = not values[f.name]
            elif f.metadata.get("scale"):
                kw[f.name] = values[f.name] * f.metadata["scale"]
            elif parse is None:
                kw[f.name] = values[f.name]
            elif values[f.name] is not None:
                kw[f.name] = parse(values[f.name])
    return config_type(**kw)


def cli_fields(config_type: type) -> list[str]:
    """Names of the fields of `config_type` (and of its nested configs) that are command-line parameters."""
    return [name for name, _, _ in _cli_fields(config_type)]


def _function(path: str) -> Callable[[Any], Any]:
    """The function named 'package.module:function', imported on first use (MuJoCo, Open3D: not for --help)."""
    module, _, attr = path.partition(":")
    return getattr(importlib.import_module(module), attr)


def config_command(cli: typer.Typer, name: str, config_type: type, run: Callable[[Any], Any] | str,
                   show: Callable[..., None], help: str, status: Callable[[Any], int] | None = None,
                   display: type | None = None, json_help: str | None = "print one JSON object") -> None:
    """Register `bopask NAME`, its parameters the fields of `config_type` (declared once there, with
    their help), then those of `display` (options of what is printed only) and `--json` (`json_help`;
    None: no `--json`): it builds the config (which validates itself), runs `run(config)` (`run` a function
    or the 'module:function' to import when the command runs, as heavy modules are), prints the
    result as one JSON object or through `show(result, config)` (`show(result, config, display_options)`
    with a `display`), and exits with `status(result)` (default 0)."""
    shown = _cli_fields(display) if display is not None else []
    names = [n for n, _, _ in _cli_fields(config_type) + shown]
    assert len(names) == len(set(names)) and "json" not in names, f"{name}: a parameter declared twice in {names}"
    params = [_parameter(*spec) for spec in _cli_fields(config_type)]
    if json_help is not None:
        params.append(inspect.Parameter("json", inspect.Parameter.KEYWORD_ONLY, annotation=bool,
                                        default=typer.Option(False, "--json", help=json_help)))
    params += [_parameter(*spec) for spec in shown]

    def command(**values: Any) -> None:
        as_json = values.pop("json", False)
        options = None if display is None else _build(display, values)
        cfg = _build(config_type, values)
        res = (_function(run) if isinstance(run, str) else run)(cfg)
        if as_json:
            emit_json(res)
        else:
            show(res, cfg) if display is None else show(res, cfg, options)
        code = status(res) if status is not None else 0
        if code:
            raise typer.Exit(code)

    command.__signature__ = inspect.Signature(params)  # type: ignore[attr-defined]
    command.__doc__ = help
    command.configs = (config_type, display)  # type: ignore[attr-defined]  # where its options are declared
    cli.command(name)(command)
