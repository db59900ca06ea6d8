"""`generate` at scale on a fixed synthetic benchmark (`bopask synth`, seed 11): frames/s and records/s;
the ratio to the time only to read and decode the same frames' images (the floor); per-layout work vs
recomputing per frame; 1 worker vs 2; local vs Ray. Goals: within 5x of the floor, >= 1.6x on 2 workers.

Every run is a fresh Python process, as a user's `bopask generate` is, writing a new OUT (no stored units,
no model cache); it imports the unit modules first and times `generate` itself (the imports, ~1 s, are
the same for every engine and are printed apart). 1 and 2 workers alternate REPEATS times; the medians
count (the fastest are printed too)."""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCENES, FRAMES, OBJECTS = 16, 12, 5
REPEATS = 5
REPO = Path(__file__).resolve().parent.parent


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


def child() -> None:
    """In a fresh process: `job` (argv[1], JSON) is "floor" or GenerateConfig options; prints one JSON line."""
    t0 = time.perf_counter()
    import importlib

    from bopask.qa.config import GenerateConfig
    from bopask.qa.generate import _UNIT_MODULES, generate

    for mod in _UNIT_MODULES:
        importlib.import_module(mod)
    t_import = time.perf_counter() - t0
    job = json.loads(sys.argv[1])
    if job.pop("floor", False):
        n, t = _floor(Path(job["root"]))
        print(json.dumps({"frames": n, "seconds": t}))
        return
    from bench import peak_rss_mb

    t = time.perf_counter()
    m = generate(GenerateConfig(seed=11, progress=False, **job))
    rss_mb, children_mb = peak_rss_mb()
    print(json.dumps({"seconds": time.perf_counter() - t, "import_s": t_import, "records": m["records"],
                      "counts": m["counts"], "layouts": m["run"]["layouts"], "frames": m["run"]["frames"],
                      "rss_mb": rss_mb, "children_rss_mb": children_mb, "retried": m["run"]["units_retried"]}))


def _fresh(env: dict[str, str] | None = None, **job) -> dict:
    """Run `child` with job in a fresh Python process (environment env, default this one's); its one JSON line."""
    code = "import sys; sys.path.insert(0, sys.argv.pop(1)); from bench.bench_generate import child; child()"
    p = subprocess.run([sys.executable, "-c", code, str(REPO), json.dumps(job, default=str)],
                       capture_output=True, text=True, env=env)
    if p.returncode != 0:
        raise RuntimeError(f"bench child failed: {p.stderr[-2000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def _qa_bytes(out: Path) -> dict[str, bytes]:
    """Every record shard of a dataset by name."""
    return {p.name: p.read_bytes() for p in sorted((out / "qa").glob("*.jsonl"))}


def main() -> None:
    from bopask.synth import SynthConfig, synth

    with tempfile.TemporaryDirectory() as tmp:
        root = synth(SynthConfig(out=Path(tmp) / "synth", scenes=SCENES, frames=FRAMES, objects=OBJECTS, seed=11))
        fl = _fresh(floor=True, root=root)
        n, t_floor = fl["frames"], fl["seconds"]
        print(f"benchmark: {SCENES} scenes x {FRAMES} frames x {OBJECTS} objects, 640x480 ({n} frames)")
        print(f"floor (read+decode rgb, depth, masks): {t_floor:.3f} s = {n / t_floor:.1f} frames/s")
        runs: dict[int, list[dict]] = {1: [], 2: []}
        for r in range(REPEATS):
            for w in (1, 2):
                runs[w].append(_fresh(root=root, out=Path(tmp) / f"w{w}_{r}", workers=w))
        secs = {w: [x["seconds"] for x in rs] for w, rs in runs.items()}
        t1, t2 = statistics.median(secs[1]), statistics.median(secs[2])
        m1 = runs[1][0]
        print(f"generate, 1 worker: {t1:.2f} s = {n / t1:.2f} frames/s, {m1['records'] / t1:.1f} records/s "
              f"({m1['records']} records: {m1['counts']})")
        print(f"  ratio to the floor: {t1 / t_floor:.1f}x (goal <= 5x)")
        print(f"generate, 2 workers: {t2:.2f} s; speed-up {t1 / t2:.2f}x (goal >= 1.6x); "
              f"fastest runs {min(secs[1]):.2f} / {min(secs[2]):.2f} s = {min(secs[1]) / min(secs[2]):.2f}x")
        print("  medians of " + "; ".join(f"{w} worker{'s' * (w > 1)}: " + ", ".join(f"{t:.2f}" for t in ts)
                                         for w, ts in secs.items()) + " s; each process imported its modules "
              f"first in {statistics.median(x['import_s'] for x in runs[1]):.2f} s")
        tr = _fresh(root=root, out=Path(tmp) / "ray", engine="ray", workers=2)["seconds"]
        print(f"generate, Ray (local, 2 CPUs): {tr:.2f} s; local 2 workers / Ray = {t2 / tr:.2f}x")
        pf = _fresh(root=root, out=Path(tmp) / "perframe", layout_tol_m=-1.0)
        print(f"per-frame recomputation (every frame its own layout): {pf['seconds']:.2f} s; "
              f"per-layout speed-up {pf['seconds'] / t1:.2f}x ({pf['layouts']} vs {m1['layouts']} layouts)")
        same = all(_qa_bytes(Path(tmp) / d) == _qa_bytes(Path(tmp) / "w1_0") for d in ("w2_0", "ray"))
        print(f"outputs identical across engines and worker counts: {same}")


if __name__ == "__main__":
    main()
