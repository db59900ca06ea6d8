"""`generate` at BOP-Ask's scale, on synthetic scenes (`bopask synth`, 320×240):

1. peak RSS of `generate` (one worker, each run a fresh process) at about 1k, 10k and 100k records, and
   records/s at each size. Goal: the largest ≤ 1.3× the smallest (memory flat in the record count).
2. side by side on the same ≥ 400 frames (all six types), in alternating rounds: 1 local worker, 2 local
   workers, and a 2-node Ray cluster on this machine (`ray start --head` + `ray start --address`, one CPU
   each, started before the timed runs as a cluster is; its workers at the local pool's priority and in its
   scheduling group, `tests.helpers_cluster`). Goals: 2 workers ≥ 1.6× 1 worker; Ray ≥ 0.8× the local 2
   workers. On a shared machine these ratios are noisy (the load average is printed): rerun on a quiet one.
3. peak RSS of `score`, `export` (llava, hf) and `report --predictions`, each in a fresh process, on a
   synthetic record set (`bench_score`'s records and noisy predictions, one 640×480 image) at 20k, 200k and
   1M records. Goal: flat in the record count (the largest ≤ 1.3× the smallest), as they stream the records.
4. projected hours for 150k LM-O-like frames (640×480, 8 objects, all six types), from the time per frame
   measured on a sample, on one 2-core machine (× the measured 2-worker speed-up) and on 10 such nodes
   (× the measured Ray/local ratio).

`python -m bench bench_scale [quick] [once] [max=N] [memory|speed|readers]`: `quick` runs sizes ÷ 10 (a smoke
run), `once` one round of part 2, `max=N` part 3 only up to N records; `memory`, `speed` or `readers` runs that
part alone (the projection needs `speed`'s ratios, and runs with it). Every figure is printed with the load
average at the time (`os.getloadavg`): on a shared machine, timings and ratios are only as good as that.
"""

from __future__ import annotations

import math
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

from bench.bench_generate import REPO, _fresh, _qa_bytes
from bench.bench_score import write_dataset

W, H = 320, 240
RSS_TYPES = ("pose", "spatial", "depth")  # the cheap types: many records per second, memory is the question
RSS_SIZES = (1_000, 10_000, 100_000)
RSS_OBJECTS, RSS_FRAMES = 8, 25  # per scene
READER_SIZES = (20_000, 200_000, 1_000_000)
SPEED_SCENES, SPEED_FRAMES, SPEED_OBJECTS = 20, 20, 5  # 400 frames
REPEATS = 2
BOP_ASK_FRAMES = 150_000


def _synth(out: Path, scenes: int, frames: int, objects: int, w: int = W, h: int = H) -> tuple[Path, float]:
    from bopask.synth import SynthConfig, synth

    t = time.perf_counter()
    root = synth(SynthConfig(out=out, scenes=scenes, frames=frames, objects=objects, seed=11, width=w, height=h))
    return root, time.perf_counter() - t


def _replicate(base: Path, n_scenes: int, out: Path) -> Path:
    """A BOP tree of n_scenes scenes whose files are hard links to base's scenes, in turn: as many frames as
    wanted without rendering them all (each scene is generated on its own, as any scene)."""
    import os
    import shutil

    shutil.copytree(base / "models", out / "models")
    for p in base.iterdir():
        if p.is_file():
            shutil.copy(p, out / p.name)
    src = sorted(d for d in (base / "test").iterdir() if d.is_dir())
    for i in range(n_scenes):
        s = src[i % len(src)]
        for f in s.rglob("*"):
            if f.is_file():
                dst = out / "test" / f"{i:06d}" / f.relative_to(s)
                dst.parent.mkdir(parents=True, exist_ok=True)
                os.link(f, dst)
    return out


def memory(tmp: Path, scale: float) -> None:
    """Part 1: peak RSS against the number of records."""
    base, t_synth = _synth(tmp / "base", 4, RSS_FRAMES, RSS_OBJECTS)
    c = _fresh(root=base, out=tmp / "cal_out", types=RSS_TYPES)
    per_frame = c["records"] / c["frames"]
    print(f"calibration: {per_frame:.1f} records per frame ({', '.join(RSS_TYPES)}; {RSS_OBJECTS} objects, {W}x{H}); "
          f"4 scenes rendered in {t_synth:.0f} s, the datasets below link them as many times as needed")
    rows = []
    for n in RSS_SIZES:
        n = int(n * scale)
        scenes = max(1, math.ceil(n / per_frame / RSS_FRAMES))
        root = _replicate(base, scenes, tmp / f"m{n}")
        r = _fresh(root=root, out=tmp / f"m{n}_out", types=RSS_TYPES)
        rows.append(r)
        print(f"  {r['records']:>7} records ({r['frames']} frames): peak RSS {r['rss_mb']:.0f} MB, "
              f"{r['records'] / r['seconds']:.0f} records/s, {r['frames'] / r['seconds']:.1f} frames/s "
              f"(load {os.getloadavg()[0]:.1f})", flush=True)
    print("generate peak RSS (VmHWM, 1 worker) at " + " / ".join(f"{r['records']:,}" for r in rows) + " records: "
          + " / ".join(f"{r['rss_mb']:.0f}" for r in rows) + f" MB; largest / smallest "
          f"{rows[-1]['rss_mb'] / rows[0]['rss_mb']:.2f} (goal <= 1.3) at {rows[-1]['records'] / rows[0]['records']:.0f}x "
          "the records")


def reader_child() -> None:
    """In a fresh process: run argv[1] (score | export-llava | export-hf | report) on OUT argv[2] (predictions argv[3]);
    prints one JSON line with the seconds and the peak RSS [MB]."""
    import json

    job, out, preds = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3])
    t = time.perf_counter()
    if job == "score":
        from bopask.score.run import ScoreConfig, score

        score(ScoreConfig(preds, out))
    elif job == "report":
        from bopask.viz.report import ReportConfig, write_report

        write_report(ReportConfig(out=out, predictions=preds, progress=False))
    else:
        from bopask.export.export import ExportConfig, export

        export(ExportConfig(out, job.removeprefix("export-"), dest=out / "export" / job))
    from bench import peak_rss_mb

    print(json.dumps({"seconds": time.perf_counter() - t, "rss_mb": peak_rss_mb()[0]}))


def _reader_fresh(job: str, out: Path, preds: Path) -> dict:
    import json
    import subprocess

    code = "import sys; sys.path.insert(0, sys.argv.pop(1)); from bench.bench_scale import reader_child; reader_child()"
    p = subprocess.run([sys.executable, "-c", code, str(REPO), job, str(out), str(preds)], capture_output=True,
                       text=True)
    if p.returncode != 0:
        raise RuntimeError(f"bench child failed: {p.stderr[-2000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def _grammatical_questions(out: Path) -> None:
    """Give `bench_score`'s records questions that end with the paper style's pixel clauses, as `generate`
    writes them (export rewrites those clauses into the asked style)."""
    import json

    from bopask.qa.grammar import compose

    for path in sorted((out / "qa").glob("*.jsonl")):
        tmp = path.with_suffix(".tmp")
        with open(path, encoding="utf-8") as src, open(tmp, "w", encoding="utf-8") as dst:
            for line in src:
                r = json.loads(line)
                q = compose(f"Question about the {r['type']}.", r["type"], tuple(r["image_size"]), "paper", "pixel")
                dst.write(json.dumps(r | {"question": q}) + "\n")
        tmp.replace(path)


def readers(tmp: Path, scale: float, max_records: float = math.inf) -> None:
    """Part 3: peak RSS of score, export and report --predictions against the number of records (sizes up to
    max_records)."""
    import json

    import numpy as np

    from bench.bench_score import H as IMG_H
    from bench.bench_score import W as IMG_W
    from bopask.io.images import write_png

    jobs = ("score", "export-llava", "export-hf", "report")
    rss: dict[str, list[float]] = {j: [] for j in jobs}
    sizes = [int(n * scale) for n in READER_SIZES if n * scale <= max_records]
    for n in sizes:
        out, preds = write_dataset(tmp / f"r{n}", n)
        _grammatical_questions(out)
        # what export and report need beyond the records: a manifest and the one image every record shows
        (out / "manifest.json").write_text(json.dumps({"config": {"coords": "pixel"}}), encoding="utf-8")
        write_png(out / "images" / "x.png", np.zeros((IMG_H, IMG_W, 3), np.uint8))  # small: hf embeds it per row
        for j in jobs:
            r = _reader_fresh(j, out, preds)
            rss[j].append(r["rss_mb"])
            print(f"  {j:<12} {n:>9,} records: peak RSS {r['rss_mb']:.0f} MB, {n / r['seconds']:,.0f} records/s "
                  f"(load {os.getloadavg()[0]:.1f})", flush=True)
        shutil.rmtree(tmp / f"r{n}")
    for j in jobs:
        print(f"{j}: peak RSS " + " / ".join(f"{v:.0f}" for v in rss[j]) + " MB at " +
              " / ".join(f"{n:,}" for n in sizes) + f" records: largest / smallest {rss[j][-1] / rss[j][0]:.2f} "
              f"(goal <= 1.3) at {sizes[-1] / sizes[0]:.0f}x the records")


def speed(tmp: Path, scale: float, repeats: int = REPEATS) -> tuple[float, float]:
    """Part 2: 1 worker, 2 workers and a 2-node Ray cluster, alternating; returns (2w/1w, ray/2w)."""
    from tests.helpers_cluster import local_cluster

    scenes = max(2, int(SPEED_SCENES * scale))
    root, _ = _synth(tmp / "speed", scenes, SPEED_FRAMES, SPEED_OBJECTS)
    n = scenes * SPEED_FRAMES
    print(f"side by side: {scenes} scenes x {SPEED_FRAMES} frames x {SPEED_OBJECTS} objects, {W}x{H}, all six types "
          f"({n} frames), {repeats} rounds")
    secs: dict[str, list[float]] = {"1 worker": [], "2 workers": [], "ray 2 nodes": []}
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (str(REPO / "src"), os.environ.get("PYTHONPATH"))
                                                        if p)}
    per_round: list[float] = []
    with local_cluster(tmp / "cluster", n_nodes=2, cpus_per_node=1, env=env) as cluster:
        for r in range(repeats):
            for name, job in (("1 worker", {"workers": 1}), ("2 workers", {"workers": 2}),
                              ("ray 2 nodes", {"engine": "ray", "address": cluster.address})):
                load = os.getloadavg()[0]
                res = _fresh(env=dict(cluster.env), root=root, out=tmp / f"s_{name.replace(' ', '_')}_{r}", **job)
                secs[name].append(res["seconds"])
                print(f"  round {r}: {name}: {res['seconds']:.1f} s ({res['records']} records; load {load:.1f} -> "
                      f"{os.getloadavg()[0]:.1f})", flush=True)
            per_round.append(secs["2 workers"][-1] / secs["ray 2 nodes"][-1])
            print(f"  round {r}: Ray / local 2 workers {per_round[-1]:.2f}x, 2 workers / 1 worker "
                  f"{secs['1 worker'][-1] / secs['2 workers'][-1]:.2f}x", flush=True)
    med = {k: statistics.median(v) for k, v in secs.items()}
    for k, t in med.items():
        print(f"{k}: median {t:.1f} s = {n / t:.2f} frames/s")
    s2, ray = med["1 worker"] / med["2 workers"], med["2 workers"] / med["ray 2 nodes"]
    print(f"2 workers / 1 worker: {s2:.2f}x (goal >= 1.6); Ray 2 nodes / local 2 workers: {ray:.2f}x (goal >= 0.8); "
          f"Ray / local per round: {', '.join(f'{x:.2f}' for x in per_round)}")
    same = all(_qa_bytes(tmp / f"s_{k.replace(' ', '_')}_0") == _qa_bytes(tmp / "s_1_worker_0") for k in secs)
    print(f"outputs identical (1 worker, 2 workers, Ray cluster): {same}")
    return s2, ray


def projection(tmp: Path, speedup2: float, ray_ratio: float) -> None:
    """Part 3: hours for BOP-Ask's 150k frames, LM-O-like."""
    root, _ = _synth(tmp / "lmo_like", 2, 5, 8, 640, 480)
    r = _fresh(root=root, out=tmp / "lmo_like_out")
    s_frame = r["seconds"] / r["frames"]
    one = BOP_ASK_FRAMES * s_frame / speedup2 / 3600
    ten = one / (10 * ray_ratio)
    print(f"LM-O-like sample (640x480, 8 objects, six types): {s_frame:.2f} s/frame on one worker "
          f"({r['records'] / r['frames']:.0f} records/frame)")
    print(f"projected for {BOP_ASK_FRAMES:,} frames: {one:.0f} h on one 2-core machine (2 workers, {speedup2:.2f}x), "
          f"{ten:.1f} h on 10 such nodes over Ray (x{ray_ratio:.2f} of local per node)")


def main() -> None:
    args = set(sys.argv[1:])
    scale = 0.1 if "quick" in args else 1.0
    max_records = min((float(a.removeprefix("max=")) for a in args if a.startswith("max=")), default=math.inf)
    parts = {"memory", "speed", "readers"} & args or {"memory", "speed", "readers"}
    with tempfile.TemporaryDirectory(prefix="bench_scale_") as tmp:
        if "memory" in parts:
            memory(Path(tmp), scale)
        if "readers" in parts:
            readers(Path(tmp), scale, max_records)
        if "speed" in parts:
            s2, ray = speed(Path(tmp), scale, 1 if "once" in args else REPEATS)
            projection(Path(tmp), s2, ray)


if __name__ == "__main__":
    main()
