"""Engines give the same unit results whatever the engine and worker count; the store is atomic."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bopask.scale.engine import EngineConfig, map_units
from bopask.scale.store import UnitStore


def _unit(seed: int) -> list[float]:
    """A deterministic, CPU-bound unit: a seeded random walk summary."""
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.normal(size=20000)).round(9)[::4000].tolist()


def _collect(cfg: EngineConfig, units: list[int]) -> list:
    out: list = [None] * len(units)
    for i, r in map_units(_unit, units, cfg):
        out[i] = r
    return out


def test_engines_agree(monkeypatch) -> None:
    # Ray workers import this module by name: let them find it (they inherit the driver's environment).
    monkeypatch.setenv("PYTHONPATH", str(Path(__file__).parent))
    units = list(range(6))
    serial = _collect(EngineConfig("local", 1), units)
    assert serial == [_unit(u) for u in units]
    assert _collect(EngineConfig("local", 2), units) == serial
    assert _collect(EngineConfig("ray", 2), units) == serial


def test_store_roundtrip_and_sweep(tmp_path: Path) -> None:
    st = UnitStore(tmp_path)
    assert not st.is_done("a/b/c")
    st.save("a/b/c", {"x": [1, 2]})
    assert st.is_done("a/b/c") and st.load("a/b/c") == {"x": [1, 2]}
    (st.dir / "junk.json.tmp123").write_text("half")
    assert st.sweep_temporaries() == 1
    assert st.done(["a/b/c", "z"]) == ["a/b/c"]
