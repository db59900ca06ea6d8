"""Engines that map a pure unit function over work units: in-process, a local process pool, or Ray.

Results are stored per unit as they arrive (`UnitStore`), so every engine and worker count gives the
same stored results, and a killed run resumes with the units it had not finished. An engine is opened
once (`open_engine`) for every map of a run, so the pool starts (or Ray initialises) once.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import ExitStack, contextmanager, redirect_stdout
from dataclasses import dataclass
from typing import Any, Literal, Protocol

from bopask.errors import WorkerDied

Engine = Literal["local", "ray"]


@dataclass(frozen=True)
class EngineConfig:
    """How to run units: `local` with `workers` processes (1 = in this process) or `ray` (at `address`)."""

    engine: Engine = "local"
    workers: int = 1
    address: str | None = None  # Ray cluster address; None starts a local Ray instance
    preload: tuple[str, ...] = ()  # modules the local workers import before their first unit


class Mapper(Protocol):
    """An open engine: `map(fn, units)` yields (unit index, fn(unit)) as units complete."""

    def __call__(self, fn: Callable[[Any], Any], units: Sequence[Any]) -> Iterator[tuple[int, Any]]: ...


_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@contextmanager
def _threads_per_worker(n: int) -> Iterator[None]:
    """Cap the native thread pools (OpenMP, BLAS) of worker processes started meanwhile at n, so that
    N workers on N cores do not oversubscribe them; the caller's own environment is restored after."""
    old = {k: os.environ.get(k) for k in _THREAD_VARS}
    os.environ.update({k: str(n) for k in _THREAD_VARS})
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _in_process(fn: Callable[[Any], Any], units: Sequence[Any]) -> Iterator[tuple[int, Any]]:
    for i, u in enumerate(units):
        yield i, fn(u)


def _pool_context(preload: Sequence[str]) -> mp.context.BaseContext:
    """fork on Linux: a worker starts in milliseconds with this process's imports and parsed data (Open3D's
    TBB and OpenBLAS are fork-safe there). Elsewhere forkserver, its server preloading the unit modules."""
    if sys.platform.startswith("linux"):
        return mp.get_context("fork")
    ctx = mp.get_context("forkserver")
    if preload:
        ctx.set_forkserver_preload(list(preload))
    return ctx


def _limit_blas_threads(n: int) -> None:
    """Worker initializer: BLAS already loaded by a forked parent ignores the environment, so cap it live."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(n)


MAX_RETRIES = 3  # times a batch whose worker died is handed to a fresh one before the run gives up


class UnitActor:
    """A Ray worker kept for the whole run: it imports the unit modules once, and what units cache in its
    process (the parsed dataset, the models, their grasp candidates) stays warm from batch to batch."""

    def __init__(self, preload: Sequence[str]) -> None:
        import importlib

        for m in preload:
            importlib.import_module(m)

    def run(self, fn: Callable[[Any], Any], batch: Sequence[Any]) -> tuple[list[Any], float]:
        """fn of each unit of a batch, in order, and the seconds they took (the driver sizes batches by it)."""
        t = time.perf_counter()
        out = [fn(u) for u in batch]
        return out, time.perf_counter() - t


BATCH_TARGET_S = 0.5  # work per Ray call: the driver's round trip between calls (ms) is then ~1% of it
MAX_BATCH = 64


def batch_size(unit_s: float | None, n_left: int, n_actors: int) -> int:
    """Units for the next Ray call: one until a unit's time is measured (unit_s, the last call's per unit),
    then about BATCH_TARGET_S of them, but at most half a fair share of what is left, so the workers end
    together (a heavy unit always goes alone)."""
    if unit_s is None:
        return 1
    by_time = int(BATCH_TARGET_S / max(unit_s, 1e-6))
    return max(1, min(MAX_BATCH, by_time, n_left // (2 * max(1, n_actors))))


class _RayMap:
    """Units over `n_actors` UnitActors started at open, each running one batch at a time from one queue
    held here (an idle actor takes the next batch, as a pool's worker does: none waits behind a busy
    one); a batch whose actor died is retried first on a fresh actor (`retried` counts those units)."""

    def __init__(self, ray: Any, n_actors: int, preload: Sequence[str]) -> None:
        self.ray, self.preload = ray, tuple(preload)
        # SPREAD: one actor per CPU across the cluster's nodes, not packed on the driver's
        self.cls = ray.remote(num_cpus=1, scheduling_strategy="SPREAD")(UnitActor)
        # started at open: their imports and caches serve every map of the run
        self.actors = [self.cls.remote(self.preload) for _ in range(max(1, n_actors))]
        self.retried = 0

    def __call__(self, fn: Callable[[Any], Any], units: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        from ray.exceptions import RayActorError

        ray = self.ray
        fn_ref = ray.put(fn)  # once: every call takes the reference, not a copy
        todo = deque(range(len(units)))
        tries: dict[int, int] = {}
        unit_s: float | None = None
        pending: dict[Any, tuple[int, Any, list[int]]] = {}  # ref → (actor slot, actor, unit indices)

        def submit(slot: int) -> None:
            if todo:
                k = batch_size(unit_s, len(todo), len(self.actors))
                idx, actor = [todo.popleft() for _ in range(min(k, len(todo)))], self.actors[slot]
                pending[actor.run.remote(fn_ref, [units[i] for i in idx])] = (slot, actor, idx)

        for slot in range(len(self.actors)):
            submit(slot)
        while pending:
            [ready], _ = ray.wait(list(pending), num_returns=1)
            slot, actor, idx = pending.pop(ready)
            try:
                results, seconds = ray.get(ready)
            except RayActorError as e:
                n = tries[idx[0]] = tries.get(idx[0], 0) + 1
                if n > MAX_RETRIES:
                    name = getattr(units[idx[0]], "id", units[idx[0]])
                    why = str(e).strip().splitlines()[-1][:300] if str(e).strip() else "no reason given"
                    raise WorkerDied(f"Ray workers died {n} times running {name} (last: {why}); the finished "
                                     "units are kept: rerun the same command to resume") from None
                self.retried += len(idx)
                self.actors[slot] = self._replace(actor)
                todo.extendleft(reversed(idx))
                submit(slot)
                continue
            unit_s = seconds / len(idx)
            submit(slot)  # before the results are handed on: the actor works while the caller stores them
            yield from zip(idx, results, strict=True)

    def _replace(self, dead: Any) -> Any:
        """A fresh actor in place of one that died."""
        try:
            self.ray.kill(dead)
        except Exception:  # noqa: BLE001 - already gone: nothing to stop
            pass
        return self.cls.remote(self.preload)


@contextmanager
def _open_ray(workers: int, address: str | None, preload: Sequence[str]) -> Iterator[Mapper]:
    import ray

    # Ray prints its nodes' error reports ("a worker died ...") on stdout, which `--json` keeps for one object
    with redirect_stdout(sys.stderr):
        started = False
        if not ray.is_initialized():
            kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
            if address:
                ray.init(address=address, **kw)
            else:
                # worker_niceness 0: Ray's default (+15) leaves its workers a fraction of the CPU a local
                # pool's get wherever anything else runs; these run at this process's priority, as those do
                ray.init(num_cpus=max(1, workers), _system_config={"worker_niceness": 0}, **kw)
            started = True
        try:
            # on a cluster, one actor per CPU it has; on a Ray started here, `workers`
            n = int(ray.cluster_resources().get("CPU", workers)) if address else workers
            yield _RayMap(ray, n, preload)
        finally:
            if started:
                ray.shutdown()


class _LazyPool:
    """A local process pool started at the first map of more than one unit (none for a resumed run)."""

    def __init__(self, cfg: EngineConfig, stack: ExitStack) -> None:
        self.cfg, self.stack = cfg, stack
        self.pool: ProcessPoolExecutor | None = None
        self.workers = 0

    def __call__(self, fn: Callable[[Any], Any], units: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        if len(units) <= 1:
            return _in_process(fn, units)
        if self.pool is None:
            module = getattr(getattr(fn, "func", fn), "__module__", None)
            preload = [m for m in (module, *self.cfg.preload) if m and m != "__main__"]
            # A fork pool starts every process at once: no more of them than the first map has units.
            self.workers = min(self.cfg.workers, len(units))
            n_threads = max(1, (os.cpu_count() or 1) // self.workers)
            self.stack.enter_context(_threads_per_worker(n_threads))
            self.pool = self.stack.enter_context(ProcessPoolExecutor(
                max_workers=self.workers, mp_context=_pool_context(preload),
                initializer=_limit_blas_threads, initargs=(n_threads,)))
        pending: dict[Future, int] = {}
        it = iter(enumerate(units))
        # Submitted now (a fork pool starts its processes at the first submit), two units in flight per
        # worker: none waits for the parent to hand out the next.
        for i, u in it:
            pending[self.pool.submit(fn, u)] = i
            if len(pending) >= 2 * self.workers:
                break
        return self._drain(fn, units, pending, it)

    def _drain(self, fn: Callable[[Any], Any], units: Sequence[Any], pending: dict[Future, int],
               it: Iterator[tuple[int, Any]]) -> Iterator[tuple[int, Any]]:
        """Yield results as they complete, submitting one more unit from `it` for each."""
        assert self.pool is not None
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in sorted(done, key=pending.__getitem__):
                i = pending.pop(f)
                try:
                    res = f.result()
                except BrokenProcessPool:
                    name = getattr(units[i], "id", units[i])
                    raise WorkerDied(f"a worker process died (killed or out of memory?) while running {name}; "
                                     "the finished units are kept: rerun the same command to resume") from None
                yield i, res
                nxt = next(it, None)
                if nxt is not None:
                    pending[self.pool.submit(fn, nxt[1])] = nxt[0]


@contextmanager
def open_engine(cfg: EngineConfig) -> Iterator[Mapper]:
    """The engine of `cfg`, open for any number of maps; closed (pool joined, Ray shut down) on exit."""
    if cfg.engine == "ray":
        with _open_ray(cfg.workers, cfg.address, cfg.preload) as run:
            yield run
    elif cfg.workers <= 1:
        yield _in_process
    else:
        with ExitStack() as stack:
            yield _LazyPool(cfg, stack)

