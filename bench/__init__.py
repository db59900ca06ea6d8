"""Benchmarks: `make bench` runs every `bench/bench_*.py` module's `main()` and prints its figures."""

from __future__ import annotations

import resource
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
# ../shared beside the clone, or beside a folder of worktrees (wt/<name>/)
SHARED_DATA = next((p / "shared" for p in REPO.parents if (p / "shared" / "data").is_dir()), REPO.parent / "shared") / "data"


def peak_rss_mb() -> tuple[float, float]:
    """(this process's peak RSS, the largest peak RSS of its finished child processes) [MB].

    The first is VmHWM of /proc/self/status, not ru_maxrss: Linux carries ru_maxrss over fork and exec, so
    a child of a large bench process would report its parent's size. Children (a local pool's forked
    workers) are counted apart: RUSAGE_CHILDREN, the largest of those waited for.
    """
    with open("/proc/self/status") as f:
        hwm_kib = next(int(line.split()[1]) for line in f if line.startswith("VmHWM:"))
    return hwm_kib / 1024, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024  # Linux: KiB
