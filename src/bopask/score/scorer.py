"""Scoring model answers against a dataset's records: parse every answer, then score each type at once.

`score_predictions(records, predictions, coords)` → `Scored` (per-sample metric arrays per type);
`summarize(scored, by)` → SPEC's output dict; `per_sample_rows(scored)` → the `--per-sample` lines.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bopask.score import metrics
from bopask.score.dialects import check_dialect, detect_dialect
from bopask.score.formats import QA_TYPES, target_points
from bopask.score.parse import parse_answer, parse_grasp_published

METRIC_VERSION = 1
METRICS: dict[str, tuple[str, ...]] = {
    "pose": ("iou",), "grasp": ("nce", "sr", "nce_sym", "sr_sym"), "trajectory": ("sr", "dist_px"),
    "rearrangement": ("recall", "precision"), "spatial": ("accuracy",), "depth": ("accuracy",),
}
BY_KEYS = ("scene", "dataset")


@dataclass
class TypeScores:
    """The scored samples of one question type, in record order; `values` maps metric → (n,) array."""

    ids: list[str] = field(default_factory=list)
    groups: list[tuple[str, str, Any]] = field(default_factory=list)  # (dataset, split, scene_id)
    valid: list[bool] = field(default_factory=list)
    parsed: list[Any] = field(default_factory=list)
    parsed_published: list[Any] = field(default_factory=list)
    gt: list[Any] = field(default_factory=list)
    size: list[tuple[int, int]] = field(default_factory=list)
    missing: int = 0
    values: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass
class Scored:
    """All scored samples by type, plus what could not be matched."""

    types: dict[str, TypeScores]
    unknown_ids: int
    order: list[tuple[str, int]]  # (type, index) in record order


def _group_key(group: tuple[str, str, Any], by: str) -> str:
    ds, split, scene = group
    if by == "dataset":
        return str(ds)
    return f"{ds}/{split}/" + (f"{scene:06d}" if isinstance(scene, int) else str(scene))


def _gt_of(qa_type: str, target: dict) -> Any:
    if qa_type in ("spatial", "depth"):
        return bool(target["label"])
    if qa_type == "rearrangement":
        return target["blockers"]
    return target_points(qa_type, target)


def score_predictions(records: Iterable[dict], predictions: dict[str, Any], coords: str | None = None) -> Scored:
    """Parse and score every record that has a prediction.

    records: `OUT/qa/*.jsonl` records; predictions: id → raw model text; coords: the dialect the
    answers are in, or None for the one each question asks (`detect_dialect`).
    """
    if coords is not None:
        check_dialect(coords)
    types = {t: TypeScores() for t in QA_TYPES}
    order: list[tuple[str, int]] = []
    seen = 0
    for rec in records:
        t = rec["type"]
        if t not in types:
            continue
        ts = types[t]
        if rec["id"] not in predictions:
            ts.missing += 1
            continue
        seen += 1
        text = predictions[rec["id"]]
        size = (int(rec["image_size"][0]), int(rec["image_size"][1]))
        dialect = coords or detect_dialect(str(rec.get("question", "")), size)
        p = parse_answer(t, text, size, dialect)
        order.append((t, len(ts.ids)))
        ts.ids.append(rec["id"])
        ts.groups.append((rec.get("dataset", "?"), rec.get("split", "?"), rec.get("scene_id")))
        ts.valid.append(p.valid)
        ts.parsed.append(p.label if t in ("spatial", "depth") else p.points)
        if t == "grasp":
            ts.parsed_published.append(parse_grasp_published(text, size, dialect))
        ts.gt.append(_gt_of(t, rec["target"]))
        ts.size.append(size)
    for t, ts in types.items():
        if ts.ids:
            ts.values = _score_type(t, ts)
    return Scored(types, len(predictions) - seen, order)


def _stack(points: list[np.ndarray | None], valid: list[bool], k: int) -> np.ndarray:
    out = np.full((len(points), k, 2), np.nan)
    for i, (p, v) in enumerate(zip(points, valid, strict=True)):
        if v and p is not None and len(p) == k:
            out[i] = p
    return out


def _score_type(t: str, ts: TypeScores) -> dict[str, np.ndarray]:
    valid = np.array(ts.valid, dtype=bool)
    size = np.array(ts.size, dtype=np.float64)
    if t == "pose":
        return {"iou": metrics.pose_iou(_stack(ts.parsed, ts.valid, 8), np.stack(ts.gt), valid)}
    if t == "grasp":
        gt = np.stack(ts.gt)
        pub = _stack(ts.parsed_published, [p is not None for p in ts.parsed_published], 5)
        nce = metrics.grasp_nce(pub, gt, size)
        sym = metrics.grasp_nce_sym(_stack(ts.parsed, ts.valid, 5), gt)
        return {"nce": nce, "sr": 100.0 * (nce < metrics.NCE_SUCCESS),
                "nce_sym": sym, "sr_sym": 100.0 * (sym < metrics.NCE_SUCCESS)}
    if t == "trajectory":
        sr, dist = metrics.trajectory_metrics([p if v else None for p, v in zip(ts.parsed, ts.valid, strict=True)],
                                              ts.gt, size)
        return {"sr": sr, "dist_px": dist}
    if t == "rearrangement":
        pts = [p if v else np.zeros((0, 2)) for p, v in zip(ts.parsed, ts.valid, strict=True)]
        recall, precision = metrics.rearrangement_metrics(pts, ts.gt, size)
        return {"recall": recall, "precision": precision}
    return {"accuracy": metrics.label_accuracy([p if v else None for p, v in zip(ts.parsed, ts.valid, strict=True)],
                                               ts.gt)}


def _mean(a: np.ndarray) -> float | None:
    a = a[~np.isnan(a)]
    return float(a.mean()) if len(a) else None


def _type_summary(t: str, ts: TypeScores, sel: np.ndarray | None = None) -> dict[str, Any]:
    valid = np.array(ts.valid, dtype=bool)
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
    types = {t: _type_summary(t, ts) for t, ts in scored.types.items() if ts.ids or ts.missing}
    overall = {"n": sum(v["n"] for v in types.values()), "invalid": sum(v["invalid"] for v in types.values()),
               "missing": sum(v["missing"] for v in types.values()), "unknown_ids": scored.unknown_ids}
    out: dict[str, Any] = {"metric_version": METRIC_VERSION, "overall": overall, "types": types}
    if by is not None:
        if by not in BY_KEYS:
            raise ValueError(f"unknown breakdown {by!r}; choose one of: {', '.join(BY_KEYS)}")
        groups: dict[str, dict[str, Any]] = {}
        for t, ts in scored.types.items():
            keys = np.array([_group_key(g, by) for g in ts.groups], dtype=object)
            for key in sorted(set(keys)):
                groups.setdefault(key, {})[t] = _type_summary(t, ts, keys == key)
        out["by"] = {by: dict(sorted(groups.items()))}
    return out


def _json_num(v: float) -> float | None:
    return None if math.isnan(v) else round(float(v), 6)


def _points_json(p: np.ndarray | None) -> list | None:
    return None if p is None else [[round(float(u), 3), round(float(v), 3)] for u, v in p]


def per_sample_rows(scored: Scored) -> Iterator[dict[str, Any]]:
    """One row per scored record, in record order: id, type, valid, parsed (points [px] or label), metrics."""
    for t, i in scored.order:
        ts = scored.types[t]
        row: dict[str, Any] = {"id": ts.ids[i], "type": t, "valid": ts.valid[i]}
        row["parsed"] = ts.parsed[i] if t in ("spatial", "depth") else _points_json(ts.parsed[i])
        if t == "grasp":
            row["parsed_published"] = _points_json(ts.parsed_published[i])
        for m in METRICS[t]:
            row[m] = _json_num(ts.values[m][i])
        yield row
