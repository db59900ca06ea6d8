"""`generate` at scale on a fixed synthetic benchmark (`bopask synth`, seed 11): frames/s and records/s;
the ratio to the time only to read and decode the same frames' images (the floor); per-layout work vs
recomputing per frame; 1 worker vs 2; local vs Ray. Goals: within 5x of the floor, >= 1.6x on 2 workers.

Every generate run starts cold (a new OUT: no stored units, no model cache) in a process that has already
imported the unit modules, as a user's second command would be; 1 and 2 workers alternate REPEATS times and
the fastest of each counts (the machine's other load only ever adds time)."""

from __future__ import annotations

import importlib
import os
import tempfile
import time
from pathlib import Path

SCENES, FRAMES, OBJECTS = 8, 12, 5
REPEATS = 3


def _floor(root: Path) -> tuple[int, float]:
    """Frames and seconds to read and decode every rgb, depth and visible-mask image once."""
    from bopask.io.bop import BopDataset

    ds = BopDataset(root)
    t = time.perf_counter()
    n = 0
    for sid in ds.scene_ids("test"):
        for fr in ds.scene("test", sid).frames():
            fr.rgb()
            fr.depth_m()
            for inst in fr.instances:
                fr.mask(inst.gt_idx, visible=True)
            n += 1
    return n, time.perf_counter() - t


def _run(root: Path, out: Path, **kw) -> tuple[dict, float]:
    from bopask.qa import generate as gen
    from bopask.qa.config import GenerateConfig

    t = time.perf_counter()
    m = gen.generate(GenerateConfig(root=root, out=out, seed=11, progress=False, **kw))
    return m, time.perf_counter() - t


def main() -> None:
    from bopask.qa.generate import _UNIT_MODULES
    from bopask.synth import SynthConfig, synth

    os.environ.setdefault("PYTHONPATH", str(Path(__file__).resolve().parent.parent / "src"))
    with tempfile.TemporaryDirectory() as tmp:
        root = synth(SynthConfig(out=Path(tmp) / "synth", scenes=SCENES, frames=FRAMES, objects=OBJECTS, seed=11))
        n, t_floor = _floor(root)
        print(f"benchmark: {SCENES} scenes x {FRAMES} frames x {OBJECTS} objects, 640x480 ({n} frames)")
        print(f"floor (read+decode rgb, depth, masks): {t_floor:.3f} s = {n / t_floor:.1f} frames/s")
        for mod in _UNIT_MODULES:
            importlib.import_module(mod)
        times: dict[int, list[float]] = {1: [], 2: []}
        manifests: dict[int, dict] = {}
        for r in range(REPEATS):
            for w in (1, 2):
                m, t = _run(root, Path(tmp) / f"w{w}_{r}", workers=w)
                times[w].append(t)
                manifests.setdefault(w, m)
        m1 = manifests[1]
        t1, t2 = min(times[1]), min(times[2])
        runs = "; ".join(f"{w} worker{'s' * (w > 1)}: " + ", ".join(f"{t:.2f}" for t in ts) for w, ts in times.items())
        print(f"generate, 1 worker: {t1:.2f} s = {n / t1:.2f} frames/s, {m1['records'] / t1:.1f} records/s "
              f"({m1['records']} records: {m1['counts']})")
        print(f"  ratio to the floor: {t1 / t_floor:.1f}x (goal <= 5x)")
        print(f"generate, 2 workers: {t2:.2f} s; speed-up {t1 / t2:.2f}x (goal >= 1.6x)")
        print(f"  fastest of {REPEATS} runs each ({runs} s)")
        mr, tr = _run(root, Path(tmp) / "ray", engine="ray", workers=2)
        print(f"generate, Ray (local, 2 CPUs): {tr:.2f} s; local 2 workers / Ray = {t2 / tr:.2f}x")
        pf, tpf = _run(root, Path(tmp) / "perframe", layout_tol_m=-1.0)
        print(f"per-frame recomputation (every frame its own layout): {tpf:.2f} s; "
              f"per-layout speed-up {tpf / t1:.2f}x ({pf['run']['layouts']} vs {m1['run']['layouts']} layouts)")
        same = all((Path(tmp) / d / "qa" / f"{t}.jsonl").read_bytes() == (Path(tmp) / "w1_0" / "qa" / f"{t}.jsonl").read_bytes()
                   for d in ("w2_0", "ray") for t in m1["counts"])
        print(f"outputs identical across engines and worker counts: {same}")


if __name__ == "__main__":
    main()
