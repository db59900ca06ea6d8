"""Engines give the same unit results whatever the engine and worker count; the store is atomic."""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bopask.errors import WorkerDied
from bopask.scale.engine import EngineConfig, open_engine
from bopask.scale.store import UnitStore

# Ray workers import this module by name and bopask from this tree: let them find both.
SRC_AND_TESTS = os.pathsep.join((str(Path(__file__).parent.parent / "src"), str(Path(__file__).parent)))


def map_units(fn: Callable[[Any], Any], units: Sequence[Any], cfg: EngineConfig) -> Iterator[tuple[int, Any]]:
    """Yield (unit index, fn(unit)) as units complete, in completion order. `fn` must be picklable."""
    if not units:
        return
    with open_engine(cfg) as run:
        yield from run(fn, units)


def _unit(seed: int) -> list[float]:
    """A deterministic, CPU-bound unit: a seeded random walk summary."""
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.normal(size=20000)).round(9)[::4000].tolist()


def _collect(cfg: EngineConfig, units: list[int]) -> list:
    out: list = [None] * len(units)
    for i, r in map_units(_unit, units, cfg):
        out[i] = r
    return out


@pytest.mark.slow
def test_engines_agree(monkeypatch) -> None:
    # Ray workers import this module by name: let them find it (they inherit the driver's environment).
    monkeypatch.setenv("PYTHONPATH", SRC_AND_TESTS)
    units = list(range(6))
    serial = _collect(EngineConfig("local", 1), units)
    assert serial == [_unit(u) for u in units]
    assert _collect(EngineConfig("local", 2), units) == serial
    assert _collect(EngineConfig("ray", 2), units) == serial


def _waits_for_the_others(unit: tuple[int, str, int]) -> bool:
    """Unit 0 blocks until every other unit has left its file in `folder` (True), or 120 s pass (False);
    the others leave theirs at once."""
    i, folder, n = unit
    if i:
        Path(folder, f"done_{i}").touch()
        return True
    deadline = time.monotonic() + 120
    while len(list(Path(folder).glob("done_*"))) < n - 1:
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


@pytest.mark.slow
def test_ray_queue_is_shared_no_unit_waits_behind_a_busy_actor(monkeypatch, tmp_path: Path) -> None:
    """While one Ray actor is held by a long unit, the other takes every remaining unit (one queue on the
    driver): none sits queued on the busy actor, which would hold unit 0 until its deadline."""
    monkeypatch.setenv("PYTHONPATH", SRC_AND_TESTS)
    n = 10
    units = [(i, str(tmp_path), n) for i in range(n)]
    assert dict(map_units(_waits_for_the_others, units, EngineConfig("ray", 2))) == {i: True for i in range(n)}


def test_ray_batches_fit_the_measured_unit_time() -> None:
    from bopask.scale.engine import BATCH_TARGET_S, batch_size

    assert batch_size(None, 1000, 2) == 1  # nothing measured yet
    assert batch_size(5.0, 1000, 2) == 1  # a heavy unit goes alone
    assert batch_size(BATCH_TARGET_S / 10, 1000, 2) == 10
    assert batch_size(1e-5, 1000, 2) <= 64
    assert batch_size(1e-5, 40, 2) == 10  # half a fair share of what is left: the workers end together
    assert batch_size(1e-5, 3, 2) == 1


def test_store_roundtrip_and_sweep(tmp_path: Path) -> None:
    st = UnitStore(tmp_path)
    assert not st.is_done("a/b/c")
    st.save("a/b/c", {"x": [1, 2]})
    assert st.is_done("a/b/c") and st.load("a/b/c") == {"x": [1, 2]}
    (st.dir / "junk.json.tmp123").write_text("half")
    assert st.sweep_temporaries() == 1
    assert st.done(["a/b/c", "z"]) == ["a/b/c"]


def _pid(_: int) -> int:
    time.sleep(0.05)  # long enough that both workers take units
    return os.getpid()


def test_one_pool_serves_every_map_of_an_open_engine() -> None:
    with open_engine(EngineConfig("local", 2)) as run:
        first = {r for _, r in run(_pid, range(6))}
        second = {r for _, r in run(_pid, range(6))}
    assert os.getpid() not in first and len(first) == 2
    assert second == first  # the same two processes: the pool started once


def _cached_in_child(models_dir: str, cache_dir: str, log: str, go) -> None:
    from bopask.grasp.cache import GraspCache
    from bopask.io.models import ModelSet

    def compute() -> tuple[np.ndarray]:
        with open(log, "a") as f:
            f.write(f"{os.getpid()}\n")
        time.sleep(0.3)  # the other process asks meanwhile
        return (np.arange(5.0),)

    go.wait()
    (val,) = GraspCache(cache_dir).model_arrays(ModelSet(Path(models_dir)).get(1), ("k",), compute)
    assert val.tolist() == [0, 1, 2, 3, 4]


def test_workers_needing_one_model_compute_it_once(synth_root: Path, tmp_path: Path) -> None:
    """Two processes asking for the same model's cached arrays at once: one computes, the other waits and
    reads them (the file lock around the model cache)."""
    ctx = mp.get_context("fork")
    go = ctx.Event()
    log = tmp_path / "computed.txt"
    procs = [ctx.Process(target=_cached_in_child, args=(str(synth_root / "models"), str(tmp_path / "cache"), str(log), go))
             for _ in range(2)]
    for p in procs:
        p.start()
    go.set()
    for p in procs:
        p.join(30)
    assert [p.exitcode for p in procs] == [0, 0]
    assert len(log.read_text().split()) == 1
    assert len(list((tmp_path / "cache").glob("obj_000001_*.npz"))) == 1


def _dies(u: int) -> int:
    if u == 3:
        os.kill(os.getpid(), signal.SIGKILL)  # as the OOM killer would
    time.sleep(0.05)
    return u


def test_a_killed_worker_is_one_clear_error() -> None:
    with pytest.raises(WorkerDied, match="worker process died"):
        for _ in map_units(_dies, list(range(8)), EngineConfig("local", 2)):
            pass


def test_forkserver_pool_where_fork_is_not_used(monkeypatch) -> None:
    """Off Linux the pool starts from a forkserver (preloading the unit's module): same results."""
    import bopask.scale.engine as engine

    monkeypatch.setenv("PYTHONPATH", SRC_AND_TESTS)
    monkeypatch.setattr(engine.sys, "platform", "darwin")
    units = list(range(4))
    assert _collect(EngineConfig("local", 2), units) == [_unit(u) for u in units]
    parents = {r for _, r in map_units(_parent_pid, units, EngineConfig("local", 2))}
    assert os.getpid() not in parents  # the workers are the server's children, not forks of this process


def _parent_pid(_: int) -> int:
    return os.getppid()


def test_no_more_worker_processes_than_units() -> None:
    with open_engine(EngineConfig("local", 16)) as run:
        results = run(_pid, range(3))
        started = len(mp.active_children())
        pids = {r for _, r in results}
    assert started <= 3 and len(pids) <= 3
