"""Scoring speed and memory: 1M predictions scored per second, beside the floor of just reading and parsing
the JSONL, and the peak RSS of `bopask score`. Goals: time <= 3x the floor, peak RSS <= 1 GB.

Writes a synthetic dataset (`qa/<type>-NNNNN.jsonl` shards of 100k records, as `generate` writes them,
640×480 images, all six types in equal parts) and a predictions file of noisy answers in both styles (with
some prose and garbage) to a temporary folder, then times, side by side in REPEATS rounds, (a) the floor:
reading every line of both files and parsing it, once with the standard library's `json.loads` and once with
`orjson.loads` (the faster parser `bopask` reads them with), (b) `bopask score` on them in a fresh process
(its peak RSS is that process's VmHWM). The ratio is printed against both floors. `python -m bench
bench_score [N]`: N records (default 1M). Each round prints the load average: on a shared machine the ratio is
only as good as that.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import orjson
from pycocotools import mask as mask_utils

W, H = 640, 480
TYPES = ("pose", "grasp", "trajectory", "rearrangement", "spatial", "depth")
LABELS = ("Grasp center", "Left finger base", "Right finger base", "Left finger tip", "Right finger tip")
BOUNDS = (f"The coordinates should obey the limits of the image, and thus x coordinate should be between (0, {W}) "
          f"and y coordinate should be between (0, {H}).")


def _masks(rng: np.random.Generator, n: int) -> list[tuple[dict, list[float]]]:
    """n rectangular blocker masks (COCO RLE) with their centre points [px]."""
    out = []
    for _ in range(n):
        m = np.zeros((H, W), dtype=np.uint8, order="F")
        u, v, w, h = rng.integers(20, W - 80), rng.integers(20, H - 80), rng.integers(15, 60), rng.integers(15, 60)
        m[v:v + h, u:u + w] = 1
        out.append(({"size": [H, W], "counts": mask_utils.encode(m)["counts"].decode("ascii")},
                    [float(u + w / 2), float(v + h / 2)]))
    return out


def _pts(a: np.ndarray) -> str:
    return "[" + ", ".join(f"[{u:.0f}, {v:.0f}]" for u, v in a) + "]"


SHARD = 100_000  # records per shard, as `generate` writes by default
REPEATS = 3  # rounds of floor and score side by side; the medians count


def write_dataset(root: Path, n: int, seed: int = 0, distinct: int = 30_000) -> tuple[Path, Path]:
    """`root/out/qa/<type>-NNNNN.jsonl` with n records and `root/preds.jsonl` with an answer for each.

    `distinct` (a multiple of 6) different questions and answers are drawn, then written n times over
    with distinct ids and scene numbers, so writing 1M lines stays fast while all n are read and scored.
    """
    from bopask.scale.shards import shard_name

    recs, preds = _templates(seed, distinct)
    qa = root / "out" / "qa"
    qa.mkdir(parents=True)
    shards: dict[str, list] = {t: [0, 0, None] for t in TYPES}  # per type: records written, shard, file
    with open(root / "preds.jsonl", "w") as fp:
        for i in range(n):
            j = i % distinct
            t = TYPES[j % 6]
            sh = shards[t]
            if sh[0] % SHARD == 0:
                if sh[2] is not None:
                    sh[2].close()
                sh[2] = open(qa / shard_name(t, sh[0] // SHARD), "w")
            sh[0] += 1
            rid = f"bench/test/{i // 1000:06d}/{i % 1000:06d}/{t}/0"
            sh[2].write(f'{{"id": "{rid}", "scene_id": {i // 1000}, "im_id": {i % 1000}, {recs[j]}\n')
            fp.write(f'{{"id": "{rid}", "prediction": {preds[j]}}}\n')
    for sh in shards.values():
        if sh[2] is not None:
            sh[2].close()
    return root / "out", root / "preds.jsonl"


def _templates(seed: int, n: int) -> tuple[list[str], list[str]]:
    """n record bodies (JSON without the opening brace, id, scene_id and im_id) and their answers (JSON strings)."""
    rng = np.random.default_rng(seed)
    masks = _masks(rng, 64)
    centers = np.round(rng.uniform([80, 80], [W - 80, H - 80], (n, 2)), 1)
    noise = rng.normal(0, 6, (n, 8, 2))
    kinds = rng.random(n)
    dumps = json.dumps
    recs, preds = [], []
    for i in range(n):
        t = TYPES[i % 6]
        c = centers[i]
        if t == "pose":
            g = c + np.array([[-30, -20], [30, -20], [30, 20], [-30, 20], [-25, -35], [35, -35], [35, 5], [-25, 5]])
            tgt = {"obj_id": 1, "gt_idx": 0, "corners_2d": g.tolist(), "corners_cam": [[0.1, 0.0, 0.5]] * 8}
            p = g + noise[i]
            pred = ('{"bbox": ' + _pts(p) + "}") if kinds[i] < 0.6 else \
                "Here are the corners: " + ", ".join(f"({u:.1f}, {v:.1f})" for u, v in p)
        elif t == "grasp":
            g = c + np.array([[0, -10], [-12, -10], [12, -10], [-12, 20], [12, 20]])
            tgt = {"obj_id": 1, "gt_idx": 0, "points_2d": dict(zip(
                ("center", "left_base", "right_base", "left_tip", "right_tip"), g.tolist(), strict=True)),
                "T_cam_from_grasp": np.eye(4).tolist(), "width_m": 0.05}
            p = g + noise[i, :5]
            pred = "".join(f"<points x={u:.0f} y={v:.0f}>{lab}</points>" for lab, (u, v) in zip(LABELS, p, strict=True)) \
                if kinds[i] < 0.5 else ", ".join(f"{lab}: [{u:.0f}, {v:.0f}]" for lab, (u, v) in zip(LABELS, p, strict=True))
        elif t == "trajectory":
            k = 2 + i % 5
            g = c + np.cumsum(rng.normal(0, 25, (k, 2)), axis=0)
            tgt = {"from": {"obj_id": 1, "gt_idx": 0}, "to": {"obj_id": 2, "gt_idx": 1}, "path_2d": g.tolist(),
                   "path_world": [[0.0, 0.0, 0.1]] * k}
            p = g + noise[i, :k]
            pred = "".join(f"<points x={u:.0f} y={v:.0f}>point{j + 1}</points>" for j, (u, v) in enumerate(p))
        elif t == "rearrangement":
            b = [masks[(i + j * 7) % 64] for j in range(1 + i % 3)]
            tgt = {"obj_id": 1, "gt_idx": 0, "blockers": [{"obj_id": 3, "gt_idx": 2, "point_2d": pt,
                                                           "mask_rle": m} for m, pt in b]}
            pred = '{"object markers": ' + _pts(np.array([pt for _, pt in b]) + noise[i, :len(b)]) + "}"
        else:
            rel = ("left_of", "behind") if t == "spatial" else ("farther", "closer")
            tgt = {"a": {"obj_id": 1, "gt_idx": 0}, "b": {"obj_id": 2, "gt_idx": 1}, "relation": rel[i % 2],
                   "label": bool(kinds[i] < 0.5)}
            pred = "Yes" if kinds[i] < 0.45 else "No, it is not."
        if kinds[i] > 0.97:
            pred = "I'm sorry, I can't help with that."
        q = f"Question {i} about the {t}." + ("" if t in ("spatial", "depth") else " " + BOUNDS)
        recs.append(dumps({"dataset": "bench", "split": "test", "image": "images/x.png", "image_size": [W, H],
                           "type": t, "question": q, "answer": "-", "target": tgt})[1:])
        preds.append(dumps(pred))
    return recs, preds


def read_floor(out: Path, preds: Path, loads=json.loads) -> tuple[float, float]:
    """(wall, CPU) seconds to read and parse (`loads`: json's or orjson's) every line of both files (what any
    scorer must do)."""
    t, c = time.perf_counter(), time.process_time()
    for path in (*sorted((out / "qa").glob("*.jsonl")), preds):
        with open(path) as f:
            for line in f:
                loads(line)
    return time.perf_counter() - t, time.process_time() - c


def child() -> None:
    """In a fresh process: score argv[1] (predictions) against argv[2] (OUT); prints one JSON line with the
    result, the seconds and the peak RSS [MB]."""
    from bench import peak_rss_mb
    from bopask.score.run import ScoreConfig, score

    t, c = time.perf_counter(), time.process_time()
    res = score(ScoreConfig(Path(sys.argv[1]), Path(sys.argv[2])))
    rss_mb, _ = peak_rss_mb()
    print(json.dumps({"seconds": time.perf_counter() - t, "cpu_s": time.process_time() - c, "rss_mb": rss_mb,
                      "res": res}))


def _score_fresh(preds: Path, out: Path) -> dict:
    import subprocess

    code = "import sys; sys.path.insert(0, sys.argv.pop(1)); from bench.bench_score import child; child()"
    repo = str(Path(__file__).resolve().parent.parent)
    p = subprocess.run([sys.executable, "-c", code, repo, str(preds), str(out)], check=True, capture_output=True,
                       text=True)
    return json.loads(p.stdout.strip().splitlines()[-1])


def main() -> None:
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 1_000_000
    import os
    import statistics

    with tempfile.TemporaryDirectory(prefix="bench_score_") as tmp:
        t = time.perf_counter()
        out, preds = write_dataset(Path(tmp), n)
        n_files = len(list((out / "qa").glob("*.jsonl")))
        print(f"wrote {n} records ({n_files} shards) and predictions in {time.perf_counter() - t:.1f} s", flush=True)
        floors: dict[str, list[tuple[float, float]]] = {"json": [], "orjson": []}  # (wall, CPU) [s]
        runs = []
        for r in range(REPEATS):  # side by side: the floors, then score, each round
            floors["json"].append(read_floor(out, preds, json.loads))
            floors["orjson"].append(read_floor(out, preds, orjson.loads))
            runs.append(_score_fresh(preds, out))
            print(f"  round {r}: wall / CPU [s]: floor json {floors['json'][-1][0]:.1f} / {floors['json'][-1][1]:.1f}, "
                  f"orjson {floors['orjson'][-1][0]:.1f} / {floors['orjson'][-1][1]:.1f}, score "
                  f"{runs[-1]['seconds']:.1f} / {runs[-1]['cpu_s']:.1f} (load {os.getloadavg()[0]:.1f})", flush=True)
    res = runs[0]["res"]
    o = res["overall"]
    total = statistics.median(r["seconds"] for r in runs)
    print(f"score: {o['n']} predictions ({o['invalid']} invalid) in {total:.1f} s = {o['n'] / total:,.0f} /s (median)")
    # on a loaded machine wall time is mostly waiting for a core: the CPU ratio is the steadier one
    for name, fl in floors.items():
        for kind, k, key in (("wall", 0, "seconds"), ("CPU", 1, "cpu_s")):
            ratios = [r[key] / f[k] for r, f in zip(runs, fl, strict=True)]
            print(f"ratio score / floor (read + {name}.loads of both files), {kind}: {statistics.median(ratios):.2f} "
                  f"(goal <= 3; median of rounds {', '.join(f'{x:.2f}' for x in ratios)}; floor "
                  f"{statistics.median(f[k] for f in fl):.1f} s)")
    print(f"peak RSS of score: {max(r['rss_mb'] for r in runs):.0f} MB (goal <= 1024 MB)")
    print("metrics:", {t: {k: round(v, 2) for k, v in d.items() if isinstance(v, float)} for t, d in res["types"].items()})


if __name__ == "__main__":
    main()
