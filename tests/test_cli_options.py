"""Every command's options are declared once, as fields of its config dataclass (issue 16): no command module
writes a typer parameter by hand, every parameter of every command is a config (or display) field with that
field's help, and the configs validate themselves, so a Python caller gets the CLI's InputError."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import pytest
import typer

from bopask.app import cli_fields
from bopask.cli import app
from bopask.errors import InputError
from bopask.export.export import ExportConfig
from bopask.grasp.run import GraspsConfig
from bopask.plan.run import BACKENDS, PlanCommandConfig
from bopask.qa.config import AskConfig, GenerateConfig
from bopask.score.run import ScoreConfig
from bopask.score.table import ScoreDisplay
from bopask.sim.run_config import SimulatePredictionsConfig, SimulateShoppingConfig
from bopask.synth.config import SynthConfig
from bopask.viz.report import ReportConfig
from bopask.world.run import SegmentConfig

COMMANDS_DIR = Path(__file__).resolve().parent.parent / "src" / "bopask" / "commands"


def registered(cli: typer.Typer, path: str = "bopask"):
    """(`bopask ...` path, the function typer calls) of every command and sub-command."""
    for info in cli.registered_commands:
        yield f"{path} {info.name}", info.callback
    for group in cli.registered_groups:
        yield from registered(group.typer_instance, f"{path} {group.name}")


REGISTERED = dict(registered(app))


def test_every_command_is_seen() -> None:
    assert {"bopask generate", "bopask score", "bopask info", "bopask demo", "bopask simulate grasps",
            "bopask simulate predictions", "bopask simulate shopping"} <= set(REGISTERED)
    assert len(REGISTERED) == 18


def test_no_command_module_declares_a_parameter_by_hand() -> None:
    by_hand = []
    for path in sorted(COMMANDS_DIR.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Attribute) and node.attr in ("Option", "Argument", "command"):
                by_hand.append(f"{path.name}:{node.lineno} .{node.attr}")
    assert not by_hand, by_hand


@pytest.mark.parametrize("path", sorted(REGISTERED))
def test_every_parameter_is_a_config_field_with_its_help(path: str) -> None:
    config_type, display = REGISTERED[path].configs
    fields = {}
    for cls in (config_type, display):
        for f in [] if cls is None else _fields(cls):
            assert f.name not in fields, f"{path}: {f.name} declared twice"
            fields[f.name] = f
    cmd = typer.main.get_command(app)
    for word in path.split()[1:]:
        cmd = cmd.commands[word]
    params = {p.name: p for p in cmd.params if p.name != "json"}
    assert set(params) == set(fields) == set(cli_fields(config_type) + (cli_fields(display) if display else []))
    for name, p in params.items():
        assert p.help == fields[name].metadata["help"], (path, name)


def _fields(cls: type) -> list[dataclasses.Field]:
    """The command-line fields of a config, those of its nested configs in their place."""
    import typing

    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        if "help" in f.metadata:
            out += _fields(hints[f.name]) if dataclasses.is_dataclass(hints[f.name]) else [f]
    return out


def test_display_options_are_not_part_of_what_is_scored() -> None:
    assert "published" in {f.name for f in dataclasses.fields(ScoreDisplay)}
    assert not {"published", "json"} & {f.name for f in dataclasses.fields(ScoreConfig)}


def test_plan_backends_are_the_planners() -> None:
    from typing import get_args

    from bopask.plan.api import Backend

    assert BACKENDS == get_args(Backend)


@pytest.mark.parametrize("make, match", [
    (lambda p: GenerateConfig(shard_size=0), "--shard-size must be at least 1"),
    (lambda p: GenerateConfig(types=("pose", "colour")), "--types: unknown"),
    (lambda p: GenerateConfig(descriptions=p / "missing.json"), "descriptions file not found"),
    (lambda p: GenerateConfig(llm_cache=p / "file.txt"), "--llm-cache must be a folder"),
    (lambda p: GenerateConfig(engine="dask"), "engine must be local or ray"),
    (lambda p: AskConfig(p, coords="metric"), "--coords must be pixel or normalized"),
    (lambda p: AskConfig(p, out=p / "file.txt"), "output exists and is not a folder"),
    (lambda p: SynthConfig(p, scenes=0), "--scenes must be at least 1"),
    (lambda p: ExportConfig(p, "csv"), "unknown format"),
    (lambda p: ExportConfig(p, val_fraction=1.5), "--val-fraction"),
    (lambda p: ReportConfig(p, coords="inches"), "unknown --coords"),
    (lambda p: GraspsConfig(p, top=0), "--top must be at least 1"),
    (lambda p: SegmentConfig(p, out=p), "--out is a folder"),
    (lambda p: PlanCommandConfig(p, backend="prm"), "unknown backend"),
    (lambda p: SimulateShoppingConfig(items=5), "--items must be 1–4"),
    (lambda p: SimulatePredictionsConfig(p, p / "a.jsonl", per_sample=p / "a.jsonl"), "would overwrite"),
    (lambda p: SimulateShoppingConfig(arm="ur5"), "--arm must be"),
])
def test_configs_validate_themselves(tmp_path: Path, make, match: str) -> None:
    (tmp_path / "file.txt").write_text("x")
    with pytest.raises(InputError, match=match):
        make(tmp_path)
