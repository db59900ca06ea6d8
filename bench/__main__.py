"""Run every benchmark module (bench/bench_*.py) in name order; each prints its own figures and ratios."""

from __future__ import annotations

import importlib
import pkgutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def main() -> None:
    import bench

    only = set(sys.argv[1:])
    for m in sorted(pkgutil.iter_modules(bench.__path__), key=lambda m: m.name):
        if not m.name.startswith("bench_") or (only and m.name not in only):
            continue
        mod = importlib.import_module(f"bench.{m.name}")
        print(f"\n== {m.name} ==", flush=True)
        mod.main()


if __name__ == "__main__":
    main()
