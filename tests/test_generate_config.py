"""`GenerateConfig` = `OutputConfig` (hashed whole with the bopask version) + `RunConfig` (not hashed): a
resume reuses stored units across run options but not across output options or an upgrade; the config
validates itself, so a Python caller gets the CLI's InputError."""

from __future__ import annotations

import subprocess
from dataclasses import fields, replace
from pathlib import Path

import pytest

import bopask.qa.generate as gen
from bopask.errors import InputError
from bopask.qa.config import GenerateConfig, OutputConfig, RunConfig
from bopask.qa.generate import config_hash, generate
from bopask.relations.spatial import RelationConfig
from helpers_cli import BOPASK

# Values for the fields whose default a generic change cannot alter validly (None, Literal, a nested config).
_OTHER = {"scenes": (0,), "frames": (0,), "sensors": ("cam1",), "coords": "normalized", "dataset_name": "x",
          "descriptions": Path(__file__), "types": ("pose",), "relations": RelationConfig(lateral_margin_m=0.05),
          "llm_url": "http://x/v1"}


def _changed(name: str, value: object) -> object:
    """A valid value of field `name` different from `value`."""
    if name in _OTHER:
        return _OTHER[name]
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1
    if isinstance(value, float):
        return value + 0.5
    if isinstance(value, Path):
        return value / "other"
    if isinstance(value, str):
        return value + "x"
    raise AssertionError(f"no changed value for {name}={value!r}")


def test_hash_changes_with_every_output_field_and_the_version(monkeypatch: pytest.MonkeyPatch) -> None:
    base = GenerateConfig()
    h = config_hash(base)
    seen = {h}
    for f in fields(OutputConfig):
        other = config_hash(replace(base, **{f.name: _changed(f.name, getattr(base, f.name))}))
        assert other not in seen, f.name
        seen.add(other)
    monkeypatch.setattr(gen, "__version__", gen.__version__ + ".post1")
    assert config_hash(base) not in seen


def test_hash_ignores_every_run_field() -> None:
    base = GenerateConfig()
    run = {"out": Path("elsewhere"), "llm_cache": Path("c"), "link_images": False, "progress": False,
           "engine": "ray", "workers": 3, "address": "10.0.0.1:6379", "overwrite": True}
    assert set(run) == {f.name for f in fields(RunConfig)}  # every run field is exercised
    assert config_hash(replace(base, **run)) == config_hash(base)
    assert not {f.name for f in fields(RunConfig)} & {f.name for f in fields(OutputConfig)}


def test_manifest_config_holds_both_parts() -> None:
    cfg = GenerateConfig(workers=2, progress=False)
    js = cfg.to_json()
    assert set(js) == {f.name for f in fields(GenerateConfig)}
    assert js["workers"] == 2 and js["progress"] is False and js["out"] == "qa_out"
    assert cfg.output_config().to_json() == {k: js[k] for k in (f.name for f in fields(OutputConfig))}
    assert cfg.run_config() == RunConfig(workers=2, progress=False)


@pytest.mark.parametrize("bad", [{"engine": "dask"}, {"workers": 0}, {"coords": "metric"}])
def test_config_validates_itself(bad: dict) -> None:
    with pytest.raises(InputError, match=next(iter(bad))):
        GenerateConfig(**bad)
    with pytest.raises(InputError):
        replace(GenerateConfig(), **bad)


def test_cli_bad_workers_is_one_line_exit_2(tmp_path: Path) -> None:
    res = subprocess.run([*BOPASK, "generate", str(tmp_path), "--out", str(tmp_path / "o"), "--workers", "0"],
                         capture_output=True, text=True)
    assert res.returncode == 2
    assert "workers must be at least 1" in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "o").exists()


def _qa_bytes(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((out / "qa").glob("*.jsonl"))}


def test_resume_reuses_units_across_run_options_not_an_upgrade(synth_root: Path, tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "qa"
    kw = {"root": synth_root, "split": "test", "out": out, "frames": (0,), "types": ("pose", "spatial")}
    first = generate(GenerateConfig(progress=True, **kw))
    n = first["run"]["units"]
    assert n >= 2 and first["run"]["units_computed"] == n
    records = _qa_bytes(out)
    again = generate(GenerateConfig(progress=False, workers=2, **kw))  # --no-progress --workers 2
    assert again["run"]["units_computed"] == 0 and again["run"]["units_resumed"] == n
    assert again["config_hash"] == first["config_hash"] and _qa_bytes(out) == records
    monkeypatch.setattr(gen, "__version__", gen.__version__ + ".post1")  # an upgrade: nothing is reused
    upgraded = generate(GenerateConfig(progress=False, **kw))
    assert upgraded["run"]["units_computed"] == n and upgraded["config_hash"] != first["config_hash"]
    assert _qa_bytes(out) == records  # same code, same bytes
    seeded = generate(GenerateConfig(progress=False, **{**kw, "seed": 1}))  # an output option: recomputed
    assert seeded["run"]["units_computed"] == n
