"""`write_report`: OUT/report/index.html (offline, self-contained) plus overlay thumbnails under it.

Reads only OUT (records, manifest, images) and, optionally, a predictions JSONL scored with
`bopask.score` and the per-sample outcomes of executing them (`bopask simulate predictions --per-sample`).
The gallery is a capped, seeded sample per type, so the same inputs write the same files.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable, Collection, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from bopask.answers.formats import POINT_TYPES, QA_TYPES, YES_NO_TYPES, target_points
from bopask.answers.records import iter_records
from bopask.config import argument, option
from bopask.errors import InputError
from bopask.io.images import read_json, read_rgb, write_png
from bopask.progress import Progress
from bopask.viz.html import Card, ReportPage, render_page
from bopask.viz.overlay import ViewBox, draw_record
from bopask.viz.plots import dataset_plots
from bopask.viz.stats import answer_class, dataset_stats, frame_key, referenced_gt_idx, scene_key

REPORT_DIR = "report"
THUMB_DIR = "img"
PER_SAMPLE_FILE = "per_sample.jsonl"
FOCUS_MARGIN = 0.4  # worst-case crops: this much room around the points, relative to their extent
FOCUS_MIN_FRAC = 0.3  # and at least this fraction of the image width
MAX_ZOOM = 4.0  # a worst-case crop is shown at most this many times its image size
NO_ANSWER = "no valid answer"
# Worst first: per type, (metric, sign) keys sorted ascending on sign × value (a missing value sorts first).
WORST_ORDER = {"pose": (("iou", 1),), "grasp": (("nce", -1), ("nce_sym", -1)),
               "trajectory": (("sr", 1), ("dist_px", -1)), "rearrangement": (("recall", 1), ("precision", 1)),
               "spatial": (("accuracy", 1),), "depth": (("accuracy", 1),)}
# A sample passes: pose IoU ≥ 50 % (the usual detection threshold); the others by SPEC's success
# definitions: grasp nce < 2, trajectory start and end within tolerance, every blocker hit, right yes/no.
PASS_RULES = {"pose": ("iou", 50.0), "grasp": ("sr", 100.0), "trajectory": ("sr", 100.0),
              "rearrangement": ("recall", 100.0), "spatial": ("accuracy", 100.0), "depth": ("accuracy", 100.0)}


@dataclass(frozen=True)
class ReportConfig:
    """out: a dataset folder written by `generate` (holds qa/*.jsonl). predictions: JSONL of
    {"id", "prediction"} to score and show. executed: the per-sample outcomes of executing answers in
    simulation (`simulate predictions --per-sample`). per_type: gallery samples per type; worst: worst
    cases per type; thumb_px: longest side of a thumbnail [px]; seed: the gallery's sample; coords: the
    predictions' coordinate dialect (None: as each question asked)."""

    out: Path = argument("dataset folder written by `bopask generate` (holds qa/)")
    predictions: Path | None = option(None, 'JSONL of {"id", "prediction"} to score and show')
    per_type: int = option(12, "gallery samples per question type")
    worst: int = option(6, "worst cases shown per type (with --predictions)")
    coords: str | None = option(None, "coordinate dialect of the predictions (default: as asked)")
    executed: Path | None = option(None, "JSONL written by `bopask simulate predictions --per-sample`: each "
                                         "card's executed outcome and the execution rate per type")
    seed: int = option(0, "seed of the gallery's sample")
    thumb_px: int = 640
    progress: bool = True  # on stderr: images drawn, rate, time left

    def __post_init__(self) -> None:
        from bopask.answers.dialects import DIALECTS

        manifest = Path(self.out) / "manifest.json"
        if manifest.is_file() and not isinstance(read_json(manifest), dict):
            raise InputError("not a manifest written by `bopask generate` (must be a JSON object)", manifest)
        if self.coords is not None and self.coords not in DIALECTS:
            raise InputError(f"unknown --coords {self.coords!r}; choose one of: {', '.join(DIALECTS)}")
        if self.executed is not None and not Path(self.executed).is_file():
            raise InputError("file not found (--executed: a `simulate predictions --per-sample` file)", self.executed)
        for name in ("per_type", "worst"):
            if getattr(self, name) < 0:
                raise InputError(f"--{name.replace('_', '-')} must be at least 0, got {getattr(self, name)}")


def gallery_ids(ids_by_type: Mapping[str, Sequence[str]], per_type: int, seed: int) -> list[str]:
    """Up to `per_type` record ids of each type, drawn with `seed` from the type's ids sorted; type order as
    in QA_TYPES (then other types by name), then by id."""
    rng = np.random.default_rng(seed)
    out: list[str] = []
    kinds = [t for t in QA_TYPES if ids_by_type.get(t)]
    kinds += sorted(t for t in ids_by_type if ids_by_type[t] and t not in QA_TYPES)
    for kind in kinds:
        pool = sorted(ids_by_type[kind])
        pick = np.sort(rng.choice(len(pool), size=min(per_type, len(pool)), replace=False))
        out += [pool[i] for i in pick]
    return out


class GalleryDraw:
    """`gallery_ids` of a record stream without holding every id: `noting` counts each type's records and sees
    whether their ids come in sorted order (as `generate` writes them), so that the ranks `gallery_ids` draws
    are stream positions, which `ids` picks in one more pass; a type whose ids came unsorted has them all
    collected in that pass, and sorted, as `gallery_ids` does."""

    def __init__(self, per_type: int, seed: int) -> None:
        self.per_type, self.seed = per_type, seed
        self.n: dict[str, int] = {}
        self.last: dict[str, str] = {}
        self.unsorted: set[str] = set()

    def noting(self, records: Iterable[dict]) -> Iterator[dict]:
        """The records as they come, each counted under its type meanwhile."""
        for r in records:
            t, rid = r["type"], r["id"]
            self.n[t] = self.n.get(t, 0) + 1
            if t in self.last and not self.last[t] < rid:
                self.unsorted.add(t)
            self.last[t] = rid
            yield r

    def ids(self, records: Callable[[], Iterable[Mapping]]) -> list[str]:
        """The ids `gallery_ids` would draw from every id `noting` saw; records: a new pass over the same stream."""
        rng = np.random.default_rng(self.seed)
        kinds = [t for t in QA_TYPES if self.n.get(t)] + sorted(t for t in self.n if t not in QA_TYPES)
        picks = {k: np.sort(rng.choice(self.n[k], size=min(self.per_type, self.n[k]), replace=False)).tolist()
                 for k in kinds}
        at = {k: set(p) for k, p in picks.items() if k not in self.unsorted}
        pools: dict[str, list[str]] = {k: [] for k in kinds if k in self.unsorted}
        found: dict[tuple[str, int], str] = {}
        pos = dict.fromkeys(at, 0)
        for r in records() if kinds else ():
            t = r["type"]
            if t in pools:
                pools[t].append(r["id"])
            elif t in at:
                if pos[t] in at[t]:
                    found[(t, pos[t])] = r["id"]
                pos[t] += 1
        for pool in pools.values():
            pool.sort()
        return [pools[k][i] if k in pools else found[(k, i)] for k in kinds for i in picks[k]]


def frame_anchors(records: Iterable[Mapping]) -> dict[str, dict[int, tuple[float, float]]]:
    """{frame key: {gt_idx: (u, v) [px]}}: where each object of a frame is, from the records that place it.

    A pose record's box centre (mean of its 8 corners) wins over a grasp center, which wins over a
    blocker's point; spatial, depth and rearrangement overlays use these to mark the objects they name.
    """
    rank: dict[tuple[str, int], int] = {}
    out: dict[str, dict[int, tuple[float, float]]] = {}
    for r in records:
        t, key = r["target"], frame_key(r)
        found: list[tuple[int, int, Sequence[float]]] = []
        if r["type"] == "pose":
            found.append((0, t["gt_idx"], np.mean(np.asarray(t["corners_2d"], float), axis=0)))
        elif r["type"] == "grasp":
            found.append((1, t["gt_idx"], t["points_2d"]["center"]))
        elif r["type"] == "rearrangement":
            found += [(2, b["gt_idx"], b["point_2d"]) for b in t["blockers"]]
        for prio, gt_idx, uv in found:
            if rank.get((key, gt_idx), 99) > prio:
                rank[(key, gt_idx)] = prio
                out.setdefault(key, {})[gt_idx] = (float(uv[0]), float(uv[1]))
    return out


@dataclass(frozen=True)
class ScoredPredictions:
    """`bopask score`'s output for the predictions, the ids of the worst cases per type, and the per-sample
    rows and raw texts by id of the records the page shows (the others are not kept)."""

    metrics: Mapping
    worst: Mapping[str, list[str]]  # {type: up to `worst` ids, worst first (invalid answers lead)}
    rows: Mapping[str, Mapping]
    texts: Mapping[str, object]

    def result(self, record_id: str) -> str:
        """pass / fail / invalid of one kept record's prediction (PASS_RULES), or missing."""
        row = self.rows.get(record_id)
        if row is None:
            return "missing"
        if not row["valid"]:
            return "invalid"
        metric, at_least = PASS_RULES[row["type"]]
        return "pass" if row.get(metric) is not None and row[metric] >= at_least else "fail"


def _worst_key(row: Mapping) -> tuple:
    """Sort key of a per-sample row, worst first: invalid before valid, then by WORST_ORDER's metrics, then id."""
    return (row["valid"], *(-np.inf if row.get(m) is None else sign * row[m] for m, sign in WORST_ORDER[row["type"]]),
            row["id"])


def worst_rows(rows: Iterable[Mapping], n: int) -> dict[str, list[Mapping]]:
    """{type: the n worst rows, worst first} of a stream of per-sample rows, types in WORST_ORDER's order;
    holds O(n) rows per type (a type's candidates are cut back to the n worst whenever they pass 4n + 64)."""
    best: dict[str, list[Mapping]] = {kind: [] for kind in WORST_ORDER}
    seen: set[str] = set()
    for r in rows:
        if r["type"] not in best:
            continue
        seen.add(r["type"])
        kept = best[r["type"]]
        kept.append(r)
        if len(kept) > 4 * n + 64:
            kept.sort(key=_worst_key)
            del kept[n:]
    return {kind: sorted(kept, key=_worst_key)[:n] for kind, kept in best.items() if kind in seen}


def score_for_report(out: Path, predictions: Path, report_dir: Path, coords: str | None = None,
                     keep: Collection[str] | None = None, worst: int = 6) -> ScoredPredictions:
    """Score predictions with `bopask score` (writing its per-sample file into the report folder), then stream
    that file keeping the rows and prediction texts of `keep` (None: every record) and of the `worst` worst
    cases per type only."""
    from bopask.answers.records import iter_jsonl, read_predictions
    from bopask.score.run import ScoreConfig, score

    per_sample = report_dir / PER_SAMPLE_FILE
    metrics = score(ScoreConfig(predictions=Path(predictions), qa=Path(out), coords=coords, per_sample=per_sample))
    rows: dict[str, Mapping] = {}

    def kept_rows() -> Iterator[dict]:
        for _, r in iter_jsonl(per_sample):
            if keep is None or r["id"] in keep:
                rows[r["id"]] = r
            yield r

    worst_by_type = worst_rows(kept_rows(), worst)
    rows.update((r["id"], r) for rs in worst_by_type.values() for r in rs)
    worst_ids = {kind: [r["id"] for r in rs] for kind, rs in worst_by_type.items()}
    texts, _ = read_predictions(Path(predictions), keep=None if keep is None else rows.keys())
    return ScoredPredictions(metrics, worst_ids, rows, texts)


@dataclass(frozen=True)
class ExecutedOutcomes:
    """Answers executed in simulation (`bopask simulate predictions --per-sample` rows): per type how many
    were executed and how many succeeded, and the outcome text of the records the page shows."""

    counts: Mapping[str, tuple[int, int]]  # {type: (executed, succeeded)}; not liftable counts as failed
    outcomes: Mapping[str, str]  # {record id: "success" | "failed: <reason>" | "not executed: <reason>"}


def outcome_text(row: Mapping) -> str:
    """One `simulate predictions --per-sample` row as a card shows it."""
    if row["success"]:
        return "success"
    return f"{'failed' if row['valid'] else 'not executed'}: {row.get('reason') or 'unknown'}"


def read_executed(path: Path, keep: Collection[str] | None = None) -> ExecutedOutcomes:
    """Stream a `simulate predictions --per-sample` file: the counts per type of every row and the outcome
    texts of the ids in `keep` (None: every id). A row without id, type, valid and success is bad input."""
    from bopask.answers.records import iter_jsonl

    counts: dict[str, list[int]] = {}
    outcomes: dict[str, str] = {}
    for n, row in iter_jsonl(Path(path)):
        if not isinstance(row, dict) or not {"id", "type", "valid", "success"} <= row.keys():
            raise InputError(f"line {n}: not a `simulate predictions --per-sample` row "
                             "(needs id, type, valid, success)", path)
        c = counts.setdefault(str(row["type"]), [0, 0])
        c[0] += 1
        c[1] += bool(row["success"])
        if keep is None or row["id"] in keep:
            outcomes[str(row["id"])] = outcome_text(row)
    return ExecutedOutcomes({t: (a, b) for t, (a, b) in counts.items()}, outcomes)


def _prediction_overlay(row: Mapping | None) -> tuple[np.ndarray | None, bool | None]:
    """What to draw of a per-sample row: points (N, 2) [px] or a yes/no label."""
    if row is None or row["parsed"] is None:
        return None, None
    if isinstance(row["parsed"], bool):
        return None, row["parsed"]
    return np.asarray(row["parsed"], float).reshape(-1, 2), None


def focus_box(record: Mapping, prediction_points: np.ndarray | None, anchors_px: Mapping[int, Sequence[float]],
              width: int, height: int) -> tuple[int, int, int, int] | None:
    """A crop (x0, y0, x1, y1) [px] of the image's aspect around what a record and its prediction show.

    The points of the truth and the prediction, and the anchors of the objects the record names, grown
    by FOCUS_MARGIN and to at least FOCUS_MIN_FRAC of the image width; None when that is the whole image,
    and for yes/no records (their answer is written in the image's corner).
    """
    if record["type"] in YES_NO_TYPES:
        return None
    pts = [np.asarray([anchors_px[g] for g in referenced_gt_idx(record) if g in anchors_px], float).reshape(-1, 2)]
    if record["type"] in POINT_TYPES:
        pts.append(target_points(record["type"], record["target"]))
    if prediction_points is not None:
        pts.append(np.asarray(prediction_points, float).reshape(-1, 2))
    p = np.concatenate(pts)
    p = p[np.all(np.isfinite(p), axis=1)]
    if not len(p):
        return None
    lo, hi = p.min(axis=0), p.max(axis=0)
    half_w = max((hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2 * width / height) * (1 + FOCUS_MARGIN)
    half_w = max(half_w, FOCUS_MIN_FRAC * width / 2)
    if half_w >= width / 2:
        return None
    half_h = half_w * height / width
    cx = float(np.clip((lo[0] + hi[0]) / 2, half_w, width - half_w))
    cy = float(np.clip((lo[1] + hi[1]) / 2, half_h, height - half_h))
    return (round(cx - half_w), round(cy - half_h), round(cx + half_w), round(cy + half_h))


def _overlay_file(cfg: ReportConfig, record: Mapping, anchors: Mapping, dest: Path, suffix: str,
                  prediction_points: np.ndarray | None = None, prediction_label: bool | None = None,
                  crop: tuple[int, int, int, int] | None = None, truth: bool = True, note: str | None = None) -> str:
    """Draw one record's overlay (on `crop` of its image, else the whole image) at the thumbnail's own
    resolution, write it under dest, and return its path relative to the report folder."""
    rgb = read_rgb(Path(cfg.out) / record["image"])
    if [rgb.shape[1], rgb.shape[0]] != list(record["image_size"]):
        raise InputError(f"image is {rgb.shape[1]}x{rgb.shape[0]}, record {record['id']} says "
                         f"{record['image_size'][0]}x{record['image_size'][1]}", Path(cfg.out) / record["image"])
    x0, y0, x1, y1 = crop if crop is not None else (0, 0, rgb.shape[1], rgb.shape[0])
    # a whole image is only ever shrunk; a crop is zoomed up to MAX_ZOOM, resampled, then drawn on
    scale = min(cfg.thumb_px / max(x1 - x0, y1 - y0), MAX_ZOOM if crop is not None else 1.0)
    try:
        img = draw_record(rgb, record, prediction_points=prediction_points, prediction_label=prediction_label,
                          anchors_px=anchors.get(frame_key(record)), view=ViewBox(x0, y0, x1, y1, scale),
                          truth=truth, note=note)
    except (ValueError, KeyError, TypeError) as e:  # a record that does not match the schema or its image
        raise InputError(f"record {record['id']}: cannot draw it ({e.__class__.__name__}: {e})", Path(cfg.out) / "qa") from None
    name = record["id"].replace("/", "_") + suffix + ".png"
    write_png(dest / name, img)
    return f"{THUMB_DIR}/{name}"


def _card(record: Mapping, image_rel: str, executed: ExecutedOutcomes | None = None, **extra) -> Card:
    return Card(id=record["id"], type=record["type"], scene=scene_key(record), answer_class=answer_class(record),
                image_rel=image_rel, question=record["question"], answer=record["answer"],
                executed=None if executed is None else executed.outcomes.get(record["id"]), **extra)


def _scored_card(cfg: ReportConfig, record: Mapping, scored: ScoredPredictions, anchors: Mapping, dest: Path,
                 beside_truth: bool, executed: ExecutedOutcomes | None = None) -> Card:
    """A card with the prediction drawn over the truth (and, when beside_truth, the truth alone next to it).
    An answer that could not be read draws nothing of the model: its image says so instead."""
    row = scored.rows.get(record["id"])
    result = scored.result(record["id"])
    pts, label = _prediction_overlay(row) if result not in ("invalid", "missing") else (None, None)
    metrics = {k: v for k, v in (row or {}).items()
               if k not in ("id", "type", "valid", "parsed", "parsed_published") and v is not None}
    text = scored.texts.get(record["id"])
    common = dict(prediction=None if text is None else str(text), metrics=metrics, result=result, executed=executed)
    note = NO_ANSWER if result == "invalid" else None
    if not beside_truth:
        return _card(record, _overlay_file(cfg, record, anchors, dest, "_pred", pts, label, note=note), **common)
    # worst cases: truth and prediction side by side, both zoomed onto the same region
    W, H = record["image_size"]
    crop = focus_box(record, pts, anchors.get(frame_key(record), {}), int(W), int(H))
    return _card(record, _overlay_file(cfg, record, anchors, dest, "_worst_truth", crop=crop),
                 pred_image_rel=_overlay_file(cfg, record, anchors, dest, "_worst_pred", pts, label, crop,
                                              truth=result not in ("invalid", "missing"), note=note), **common)


def write_report(cfg: ReportConfig) -> Path:
    """Write OUT/report/index.html and its thumbnails; returns the path of index.html.

    The report is built in a temporary folder that replaces OUT/report only when whole, so bad input
    met half-way (an unreadable image, a record that cannot be drawn) leaves the previous report as it was.
    """
    out = Path(cfg.out)
    report_dir = out / REPORT_DIR
    tmp = out / f".{REPORT_DIR}.tmp{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        _build_report(cfg, tmp)
        if report_dir.is_dir():  # our own folder: stale thumbnails of an earlier run would linger
            shutil.rmtree(report_dir)
        tmp.rename(report_dir)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return report_dir / "index.html"


def _build_report(cfg: ReportConfig, report_dir: Path) -> None:
    """Write index.html, its thumbnails and (with predictions) the per-sample scores into report_dir.

    The records are streamed four times: for the statistics (and the count of each type), for the gallery's
    ids, for the records the page shows, for the object anchors of their frames; only what the page shows is
    kept."""
    out = Path(cfg.out)
    manifest = read_json(out / "manifest.json") if (out / "manifest.json").is_file() else {}
    draw = GalleryDraw(cfg.per_type, cfg.seed)
    stats = dataset_stats(draw.noting(iter_records(out)))
    img_dir = report_dir / THUMB_DIR
    img_dir.mkdir(parents=True)
    shown = draw.ids(lambda: iter_records(out))
    scored = None if cfg.predictions is None else score_for_report(out, cfg.predictions, report_dir, cfg.coords,
                                                                   keep=set(shown), worst=cfg.worst)
    if scored is not None:  # where the per-sample file will be once the folder is in place
        scored = replace(scored, metrics={**scored.metrics, "per_sample": str(out / REPORT_DIR / PER_SAMPLE_FILE)})
    worst_ids = {} if scored is None else scored.worst
    wanted = set(shown).union(*worst_ids.values())
    executed = None if cfg.executed is None else read_executed(Path(cfg.executed), keep=wanted)
    by_id = {r["id"]: r for r in iter_records(out) if r["id"] in wanted}
    frames = {frame_key(r) for r in by_id.values()}
    anchors = frame_anchors(r for r in iter_records(out) if frame_key(r) in frames)
    gallery = []
    with Progress(len(shown) + sum(map(len, worst_ids.values())), "report", "card", enabled=cfg.progress) as bar:
        for r in (by_id[i] for i in shown):
            if scored is None:
                gallery.append(_card(r, _overlay_file(cfg, r, anchors, img_dir, ""), executed))
            else:
                gallery.append(_scored_card(cfg, r, scored, anchors, img_dir, beside_truth=False, executed=executed))
            bar.update()
        worst = None
        if scored is not None:
            worst = {}
            for t, ids in worst_ids.items():
                worst[t] = []
                for i in ids:
                    worst[t].append(_scored_card(cfg, by_id[i], scored, anchors, img_dir, beside_truth=True,
                                                 executed=executed))
                    bar.update()
    page = ReportPage(title=f"bopask report — {out.resolve().name}", summary=stats.summary(), manifest=manifest, plots=dataset_plots(stats),
                      gallery=gallery, scores=None if scored is None else scored.metrics, worst=worst,
                      executed=None if executed is None else executed.counts,
                      sample=f"a seeded sample of up to {cfg.per_type} per type, of {stats.n_records} records")
    (report_dir / "index.html").write_text(render_page(page), encoding="utf-8")
