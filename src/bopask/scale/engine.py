"""Engines that map a pure unit function over work units: in-process, a local process pool, or Ray.

Results are stored per unit as they arrive (`UnitStore`), so every engine and worker count gives the
same stored results, and a killed run resumes with the units it had not finished.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Literal

Engine = Literal["local", "ray"]


@dataclass(frozen=True)
class EngineConfig:
    """How to run units: `local` with `workers` processes (1 = in this process) or `ray` (at `address`)."""

    engine: Engine = "local"
    workers: int = 1
    address: str | None = None  # Ray cluster address; None starts a local Ray instance
    preload: tuple[str, ...] = ()  # modules the local workers import before their first unit


_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@contextmanager
def _threads_per_worker(n: int) -> Iterator[None]:
    """Cap the native thread pools (OpenMP: Open3D; BLAS) of worker processes started meanwhile at n, so that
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


def _run_local_pool(fn: Callable[[Any], Any], units: Sequence[Any], workers: int,
                    preload: Sequence[str] = ()) -> Iterator[tuple[int, Any]]:
    # forkserver: open3d and BLAS threads do not survive a plain fork reliably. Preloading the unit
    # function's module in the server makes each worker start with it (and its heavy imports) loaded.
    ctx = mp.get_context("forkserver")
    module = getattr(getattr(fn, "func", fn), "__module__", None)
    preload = [m for m in (module, *preload) if m and m != "__main__"]
    if preload:
        ctx.set_forkserver_preload(preload)
    with _threads_per_worker(max(1, (os.cpu_count() or 1) // workers)), \
            ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        pending: dict[Future, int] = {}
        it = iter(enumerate(units))
        for i, u in it:
            pending[pool.submit(fn, u)] = i
            if len(pending) >= 2 * workers:
                break
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                i = pending.pop(f)
                yield i, f.result()
                nxt = next(it, None)
                if nxt is not None:
                    pending[pool.submit(fn, nxt[1])] = nxt[0]


def _apply(fn: Callable[[Any], Any], unit: Any) -> Any:
    return fn(unit)


def _run_ray(fn: Callable[[Any], Any], units: Sequence[Any], workers: int, address: str | None) -> Iterator[tuple[int, Any]]:
    import ray

    started = False
    if not ray.is_initialized():
        kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
        if address:
            ray.init(address=address, **kw)
        else:
            ray.init(num_cpus=max(1, workers), **kw)
        started = True
    try:
        # ray.remote takes plain functions only; a functools.partial travels as an argument.
        remote = ray.remote(_apply)
        fn_ref = ray.put(fn)
        refs = {remote.remote(fn_ref, u): i for i, u in enumerate(units)}
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for r in ready:
                yield refs[r], ray.get(r)
    finally:
        if started:
            ray.shutdown()


def map_units(fn: Callable[[Any], Any], units: Sequence[Any], cfg: EngineConfig) -> Iterator[tuple[int, Any]]:
    """Yield (unit index, fn(unit)) as units complete, in completion order. `fn` must be picklable."""
    if not units:
        return
    if cfg.engine == "ray":
        yield from _run_ray(fn, units, cfg.workers, cfg.address)
    elif cfg.workers <= 1 or len(units) == 1:
        for i, u in enumerate(units):
            yield i, fn(u)
    else:
        yield from _run_local_pool(fn, units, cfg.workers, cfg.preload)
