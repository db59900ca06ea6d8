"""Scoring model answers against a dataset's records: parse the answers and score each type at once, a chunk
of CHUNK records at a time (memory bounded by the chunk, not by the dataset).

`score_predictions(records, predictions, coords, on_rows)` → `Scored` (per-sample metric arrays per type;
each chunk's `--per-sample` lines handed to `on_rows` as they are scored); `summarize(scored, by)` → SPEC's
output dict.
"""

from __future__ import annotations

import gc
import math
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from itertools import chain
from typing import Any

import numpy as np

from bopask.answers.batch_parse import PointAnswers, read_labels, read_point_answers
from bopask.answers.dialects import DIALECTS, check_dialect, detect_dialect, from_pixels, to_pixels
from bopask.answers.formats import GRASP_KEYS, QA_TYPES, YES_NO_TYPES
from bopask.score import metrics

METRIC_VERSION = 1
METRICS: dict[str, tuple[str, ...]] = {
    "pose": ("iou",), "grasp": ("nce", "sr", "nce_sym", "sr_sym"), "trajectory": ("sr", "dist_px"),
    "rearrangement": ("recall", "precision"), "spatial": ("accuracy",), "depth": ("accuracy",),
}
BY_KEYS = ("scene", "dataset")
CHUNK = 10_000  # records parsed and scored at a time: ~6 KB each while they are (50k held 300 MB), no slower


@dataclass
class TypeScores:
    """The scored samples of one question type, in record order; `values` maps metric → (n,) array.

    Filled record by record (`ids` … `dialects`), then read all at once: `points` (the lenient reading,
    point types), `published` (BOP-Ask's grasp reading), `labels` (yes/no types), `valid` (n,) bool.
    """

    ids: list[str] = field(default_factory=list)
    groups: list[tuple[str, str, Any]] = field(default_factory=list)  # (dataset, split, scene_id)
    texts: list[Any] = field(default_factory=list)
    targets: list[Any] = field(default_factory=list)  # the part its metrics read (`_KEPT`)
    size: list[tuple[int, int]] = field(default_factory=list)
    dialects: list[str] = field(default_factory=list)  # "" for yes/no types
    answers: list[Any] = field(default_factory=list)  # the record's `answer` text (None when absent)
    gt_dialects: list[str] = field(default_factory=list)  # the dialect each record's answer is written in
    missing: int = 0
    points: PointAnswers | None = None
    published: PointAnswers | None = None
    labels: list[bool | None] = field(default_factory=list)
    valid: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    values: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass
class TypeTotals:
    """One type's scored samples over the whole run, in record order: `valid` (n,) bool, `values` metric →
    (n,) float, `group` (n,) int32 indices into `Scored.groups`; `missing`: its records without a prediction."""

    valid: np.ndarray
    values: dict[str, np.ndarray]
    group: np.ndarray
    missing: int = 0


@dataclass
class Scored:
    """All scored samples by type, plus what could not be matched."""

    types: dict[str, TypeTotals]
    groups: list[tuple[str, str, Any]]  # (dataset, split, scene_id) of each group index
    unknown_ids: int
    dialect_hint: str | None = None  # one line when the answers look written in another coordinate dialect


def _group_key(group: tuple[str, str, Any], by: str) -> str:
    ds, split, scene = group
    if by == "dataset":
        return str(ds)
    return f"{ds}/{split}/" + (f"{scene:06d}" if isinstance(scene, int) else str(scene))


RowSink = Callable[[list[dict[str, Any]]], None]


def score_predictions(records: Iterable[dict], predictions: dict[str, Any], coords: str | None = None,
                      on_rows: RowSink | None = None) -> Scored:
    """Parse and score every record that has a prediction, CHUNK records at a time.

    records: `OUT/qa/*.jsonl` records (streamed); predictions: id → raw model text; coords: the dialect the
    answers are in, or None for the one each question asks (`detect_dialect`). on_rows: receives each
    chunk's per-sample rows (`--per-sample`), in record order.
    """
    if coords is not None:
        check_dialect(coords)
    # answers may hold any number (1e300): overflow inside the geometry scores 0, it must not print warnings
    with _cyclic_gc_paused(), np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _score_all(records, predictions, coords, on_rows)


@contextmanager
def _cyclic_gc_paused() -> Iterator[None]:
    """Pause Python's cycle collector: parsed JSON holds no cycles, and with a million records kept its
    full passes would cost more than the scoring (reference counting still frees everything)."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


class _Totals:
    """What the chunks add up to: per type its chunks' arrays, the group table, the dialect-hint samples."""

    def __init__(self) -> None:
        self.parts: dict[str, dict[str, list[np.ndarray]]] = {
            t: {"valid": [], "group": [], **{m: [] for m in METRICS[t]}} for t in QA_TYPES}
        self.groups: dict[tuple[str, str, Any], int] = {}
        self.samples: dict[str, list[tuple[np.ndarray, np.ndarray, tuple[int, int], str]]] = {t: [] for t in QA_TYPES}

    def add(self, t: str, ts: TypeScores, truth: Any) -> None:
        """A scored chunk of type t."""
        p = self.parts[t]
        p["valid"].append(ts.valid)
        p["group"].append(np.array([self.groups.setdefault(g, len(self.groups)) for g in ts.groups], dtype=np.int32))
        for m in METRICS[t]:
            p[m].append(ts.values[m])
        if len(self.samples[t]) < HINT_SAMPLES:  # the first valid answers in record order, as over one chunk
            self.samples[t] += _hint_samples(t, ts, truth)[:HINT_SAMPLES - len(self.samples[t])]

    def totals(self, t: str, missing: int) -> TypeTotals:
        p = self.parts[t]

        def cat(k: str, dtype: Any) -> np.ndarray:
            return np.concatenate(p[k]) if p[k] else np.zeros(0, dtype=dtype)
        return TypeTotals(cat("valid", bool), {m: cat(m, np.float64) for m in METRICS[t]}, cat("group", np.int32),
                          missing)


def _score_all(records: Iterable[dict], predictions: dict[str, Any], coords: str | None,
               on_rows: RowSink | None) -> Scored:
    rows: dict[str, list[tuple]] = {t: [] for t in QA_TYPES}
    missing = dict.fromkeys(QA_TYPES, 0)
    order: list[tuple[str, int]] = []
    acc = _Totals()
    matched = 0
    absent = object()

    def flush() -> None:
        chunk = {}
        for t in QA_TYPES:
            if rows[t]:
                chunk[t] = ts = _collect(rows[t], 0)
                _read_answers(t, ts)
                ts.values, truth = _score_type(t, ts)
                acc.add(t, ts, truth)
                rows[t] = []
        if on_rows is not None:
            on_rows(list(_chunk_rows(chunk, order)))
        order.clear()

    for rec in records:  # one small tuple per record here; the columns are split per type at each flush
        t = rec["type"]
        r = rows.get(t)
        if r is None:
            continue
        text = predictions.get(rec["id"], absent)
        if text is absent:
            missing[t] += 1
            continue
        wh = rec["image_size"]
        size = (int(wh[0]), int(wh[1]))
        if t in YES_NO_TYPES:
            asked = dialect = ""
        else:
            asked = detect_dialect(str(rec.get("question", "")), size)
            dialect = coords or asked
        order.append((t, len(r)))
        matched += 1
        # only the part of the target the metrics read is kept
        r.append((rec["id"], (rec.get("dataset", "?"), rec.get("split", "?"), rec.get("scene_id")), text,
                  _KEPT[t](rec["target"]), size, dialect, rec.get("answer"), asked))
        if len(order) >= CHUNK:
            flush()
    flush()
    types = {t: acc.totals(t, missing[t]) for t in QA_TYPES}
    return Scored(types, list(acc.groups), len(predictions) - matched, dialect_hint(acc.samples))


HINT_SAMPLES = 300  # answers per point type that the dialect check reads
_HINT_OFF = 0.05  # of the image diagonal: a median point error above this is off enough to look for a reason
_HINT_GAIN = 4.0  # another dialect must cut the median point error by this factor to be named


def _hint_samples(t: str, ts: TypeScores, truth: Any) -> list[tuple[np.ndarray, np.ndarray, tuple[int, int], str]]:
    """(points as scored (k, 2) [px], truth (k, 2) [px], (W, H), dialect scored in) of up to HINT_SAMPLES
    valid answers of a pose, grasp or trajectory type (a trajectory by its two ends)."""
    if t not in ("pose", "grasp", "trajectory"):
        return []
    out = []
    for i in np.flatnonzero(ts.valid)[:HINT_SAMPLES].tolist():
        p, g = ts.points.of(i), truth.of(i) if isinstance(truth, PointAnswers) else truth[i]
        if t == "trajectory":
            p, g = p[[0, -1]], g[[0, -1]]
        if len(p) == len(g):
            out.append((p, g, ts.size[i], ts.dialects[i]))
    return out


def dialect_hint(samples: dict[str, list[tuple[np.ndarray, np.ndarray, tuple[int, int], str]]]) -> str | None:
    """One line naming the coordinate dialect the answers look written in, when it is not the one they were
    scored in. Per type (samples: `_hint_samples` by type), the points as written (`from_pixels` in the
    dialect scored) are read in every dialect; one that cuts the median point error [px] by _HINT_GAIN to within
    _HINT_OFF of the diagonal, where the scored one is off by more, is named. None when no type shows that."""
    found: dict[str, list[tuple[str, float, float, list[str]]]] = {}
    for t, rows in samples.items():
        if not rows:
            continue
        diag = float(np.median([np.hypot(*size) for _, _, size, _ in rows]))
        used = float(np.median([np.hypot(*(p - g).T).mean() for p, g, _, _ in rows]))
        if used <= _HINT_OFF * diag:
            continue
        written = [(from_pixels(p, size, d), g, size) for p, g, size, d in rows]
        err = {d: float(np.median([np.hypot(*(to_pixels(w, size, d) - g).T).mean() for w, g, size in written]))
               for d in DIALECTS}
        best = min(err, key=lambda d: err[d])
        scored_in = sorted({d for _, _, _, d in rows})
        if err[best] * _HINT_GAIN <= used and err[best] <= _HINT_OFF * diag and best not in scored_in:
            found.setdefault(best, []).append((t, err[best], used, scored_in))
    if not found:
        return None
    best, hits = next(iter(found.items()))
    scored_in = sorted({d for *_, ds in hits for d in ds})
    return (f"{', '.join(t for t, *_ in hits)} answers look written in {best} coordinates, not "
            f"{' / '.join(scored_in)}: median point error {max(e for _, e, _, _ in hits):,.1f} px that way, "
            f"{min(u for _, _, u, _ in hits):,.0f} px as scored; score with --coords {best}")


# the part of a record's target that its type's metrics read
_KEPT = {"pose": lambda tg: tg["corners_2d"], "grasp": lambda tg: [tg["points_2d"][k] for k in GRASP_KEYS],
         "trajectory": lambda tg: tg["path_2d"], "rearrangement": lambda tg: tg["blockers"],
         "spatial": lambda tg: bool(tg["label"]), "depth": lambda tg: bool(tg["label"])}


def _collect(rows: list[tuple], missing: int) -> TypeScores:
    """One type's records as columns."""
    if not rows:
        return TypeScores(missing=missing)
    ids, groups, texts, targets, size, dialects, answers, asked = (list(c) for c in zip(*rows, strict=True))
    return TypeScores(ids=ids, groups=groups, texts=texts, targets=targets, size=size, dialects=dialects,
                      answers=answers, gt_dialects=asked, missing=missing)


def _read_answers(t: str, ts: TypeScores) -> None:
    if t in YES_NO_TYPES:
        ts.labels = read_labels(ts.texts)
        ts.valid = np.array([p is not None for p in ts.labels], dtype=bool)
    else:
        ts.points, ts.published = read_point_answers(t, ts.texts, ts.size, ts.dialects)
        ts.valid = ts.points.valid


def _stack(a: PointAnswers, valid: np.ndarray, k: int) -> np.ndarray:
    """(n, k, 2) [px]: each valid answer of exactly k points, NaN elsewhere."""
    out = np.full((len(valid), k, 2), np.nan)
    take = np.flatnonzero(valid & (a.counts == k))
    rows = (a.offsets[take][:, None] + np.arange(k)[None, :]).ravel()
    out[take] = a.points[rows].reshape(-1, k, 2)
    return out


_FIXED = {"pose": 8, "grasp": 5}  # points of each answer of a fixed-size point type


def _truth(t: str, ts: TypeScores) -> Any:
    """What each answer is scored against: the record's `answer` as written, read as a prediction would be
    (in the dialect its question asks), so that an answer equal to the label scores exactly perfect, as
    BOP-Ask's published scorer parses its GT answer. A record without a readable answer of the right
    shape falls back to its float `target`. Pose and grasp: (n, k, 2) [px]; trajectory: PointAnswers
    (≥ 2 points each when read, else the target's path); yes/no types: a bool each."""
    if t in YES_NO_TYPES:
        labels = read_labels(ts.answers)
        return [g if a is None else a for a, g in zip(labels, ts.targets, strict=True)]
    read, _ = read_point_answers(t, ts.answers, ts.size, ts.gt_dialects)
    if t in _FIXED:
        k = _FIXED[t]
        fits = read.valid & (read.counts == k)
        target = np.array(ts.targets, dtype=np.float64).reshape(-1, k, 2)
        return np.where(fits[:, None, None], _stack(read, fits, k), target)
    # trajectory: a read answer needs two points; paths are laid end to end, the read ones' first
    fits = read.valid & (read.counts >= 2)
    t_counts = np.fromiter(map(len, ts.targets), dtype=np.int64, count=len(ts.targets))
    t_points = np.array(list(chain.from_iterable(ts.targets)), dtype=np.float64).reshape(-1, 2)
    src = np.concatenate([read.points, t_points])
    src_off = np.where(fits, read.offsets, len(read.points) + np.cumsum(t_counts) - t_counts)
    counts = np.where(fits, read.counts, t_counts)
    offsets = np.cumsum(counts) - counts
    points = src[np.repeat(src_off - offsets, counts) + np.arange(int(counts.sum()))]
    return PointAnswers(points, offsets, counts, np.ones(len(counts), dtype=bool))


def _score_type(t: str, ts: TypeScores) -> tuple[dict[str, np.ndarray], Any]:
    """The per-sample metric arrays of one type, and the truth they were scored against (`_truth`)."""
    valid = ts.valid
    size = np.array(ts.size, dtype=np.float64)
    truth = _truth(t, ts) if t != "rearrangement" else ts.targets  # blockers are scored by their masks
    if t == "pose":
        return {"iou": metrics.pose_iou(_stack(ts.points, valid, 8), truth, valid)}, truth
    if t == "grasp":
        nce = metrics.grasp_nce(_stack(ts.published, ts.published.valid, 5), truth, size)
        sym = metrics.grasp_nce_sym(_stack(ts.points, valid, 5), truth)
        return {"nce": nce, "sr": 100.0 * (nce < metrics.NCE_SUCCESS),
                "nce_sym": sym, "sr_sym": 100.0 * (sym < metrics.NCE_SUCCESS)}, truth
    if t == "trajectory":
        a = ts.points
        sr, dist = metrics.trajectory_paths_metrics(a.points, a.offsets, np.where(valid, a.counts, -1),
                                                    truth.points, truth.offsets, truth.counts, size)
        return {"sr": sr, "dist_px": dist}, truth
    if t == "rearrangement":
        empty = np.zeros((0, 2))
        pts = [ts.points.of(i) if v else empty for i, v in enumerate(valid.tolist())]
        recall, precision = metrics.rearrangement_metrics(pts, ts.targets, size)
        return {"recall": recall, "precision": precision}, truth
    return {"accuracy": metrics.label_accuracy([p if v else None for p, v in zip(ts.labels, valid.tolist(), strict=True)],
                                               truth)}, truth


def _mean(a: np.ndarray) -> float | None:
    a = a[~np.isnan(a)]
    return float(a.mean()) if len(a) else None


def _type_summary(t: str, ts: TypeTotals, sel: np.ndarray | None = None) -> dict[str, Any]:
    valid = ts.valid
    if sel is not None:
        valid = valid[sel]
    out: dict[str, Any] = {"n": int(len(valid)), "invalid": int((~valid).sum())}
    if sel is None:
        out["missing"] = ts.missing
    for m in METRICS[t]:
        out[m] = _mean(ts.values[m] if sel is None else ts.values[m][sel]) if len(valid) else None
    return out


def summarize(scored: Scored, by: str | None = None) -> dict[str, Any]:
    """SPEC's score output: `metric_version`, `overall` counts, per type `n`, `invalid`, `missing` and
    metrics, and with `by` ("scene" | "dataset") the same per group under `by`."""
    types = {t: _type_summary(t, ts) for t, ts in scored.types.items() if len(ts.valid) or ts.missing}
    overall = {"n": sum(v["n"] for v in types.values()), "invalid": sum(v["invalid"] for v in types.values()),
               "missing": sum(v["missing"] for v in types.values()), "unknown_ids": scored.unknown_ids}
    out: dict[str, Any] = {"metric_version": METRIC_VERSION, "overall": overall, "types": types}
    if scored.dialect_hint:
        out["notes"] = [scored.dialect_hint]
    if by is not None:
        if by not in BY_KEYS:
            raise ValueError(f"unknown breakdown {by!r}; choose one of: {', '.join(BY_KEYS)}")
        groups: dict[str, dict[str, Any]] = {}
        key_of = np.array([_group_key(g, by) for g in scored.groups], dtype=object)
        for t, ts in scored.types.items():
            keys = key_of[ts.group] if len(ts.group) else np.zeros(0, dtype=object)
            for key in sorted(set(keys)):
                groups.setdefault(key, {})[t] = _type_summary(t, ts, keys == key)
        out["by"] = {by: dict(sorted(groups.items()))}
    return out


def _json_num(v: float) -> float | None:
    return None if math.isnan(v) else round(float(v), 6)


def _points_json(p: np.ndarray | None) -> list | None:
    return None if p is None else [[round(float(u), 3), round(float(v), 3)] for u, v in p]


def _chunk_rows(chunk: dict[str, TypeScores], order: list[tuple[str, int]]) -> Iterator[dict[str, Any]]:
    """One row per scored record of a chunk, in record order (`order`: (type, index in the chunk)): id, type,
    valid, parsed (points [px] or label), metrics."""
    valid = {t: ts.valid.tolist() for t, ts in chunk.items()}
    for t, i in order:
        ts = chunk[t]
        row: dict[str, Any] = {"id": ts.ids[i], "type": t, "valid": valid[t][i]}
        row["parsed"] = ts.labels[i] if t in YES_NO_TYPES else _points_json(ts.points.of(i))
        if t == "grasp":
            row["parsed_published"] = _points_json(ts.published.of(i))
        for m in METRICS[t]:
            row[m] = _json_num(ts.values[m][i])
        yield row
