"""Dataset statistics of a list of QA records: what the report's plots and tables show.

Pure: records in (dicts as in OUT/qa/*.jsonl), numbers out. Lengths: `path_length_m` [m] along
`path_world`, `path_length_px` [px] along `path_2d`.
"""

from __future__ import annotations

from array import array
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from bopask.answers.formats import QA_TYPES, YES_NO_TYPES


def frame_key(record: Mapping) -> str:
    """`dataset/split/scene/im` of a record: the frame its image shows."""
    return f"{record['dataset']}/{record['split']}/{record['scene_id']:06d}/{record['im_id']:06d}"


def scene_key(record: Mapping) -> str:
    """`dataset/split/scene` of a record."""
    return f"{record['dataset']}/{record['split']}/{record['scene_id']:06d}"


def answer_class(record: Mapping) -> str:
    """`yes` / `no` for spatial and depth records, `points` for the others (the report's answer filter)."""
    if record["type"] in YES_NO_TYPES:
        return "yes" if record["target"]["label"] else "no"
    return "points"


def referenced_gt_idx(record: Mapping) -> set[int]:
    """The instances (gt_idx) of its frame that a record names: subject, blockers, pair members."""
    t = record["target"]
    out = {t["gt_idx"]} if "gt_idx" in t else set()
    for k in ("from", "to", "a", "b"):
        if k in t:
            out.add(t[k]["gt_idx"])
    out.update(b["gt_idx"] for b in t.get("blockers", ()))
    return out


def _ints() -> array:
    return array("q")


def _floats() -> array:
    return array("d")


@dataclass
class DatasetStats:
    """Counts and distributions of a dataset; the sequences are per record (or per frame for objects), typed
    arrays (8 bytes a value, as a million records need) that read as lists of numbers."""

    n_records: int = 0
    per_type: dict[str, int] = field(default_factory=dict)
    per_scene: dict[str, int] = field(default_factory=dict)
    yes_no: dict[str, dict[str, int]] = field(default_factory=dict)
    answer_chars: dict[str, array] = field(default_factory=dict)
    path_waypoints: array = field(default_factory=_ints)
    path_length_m: array = field(default_factory=_floats)
    path_length_px: array = field(default_factory=_floats)
    blockers_per_record: array = field(default_factory=_ints)
    objects_per_frame: array = field(default_factory=_ints)
    n_frames: int = 0

    def summary(self) -> dict:
        """The headline numbers (for tables and `--json`)."""
        return {"records": self.n_records, "frames": self.n_frames, "scenes": len(self.per_scene),
                "per_type": self.per_type, "yes_no": self.yes_no}


def _polyline_length(points: np.ndarray) -> float:
    """Length of a polyline (N, D) in its units."""
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum()) if len(points) > 1 else 0.0


def dataset_stats(records: Iterable[Mapping]) -> DatasetStats:
    """Statistics of records (OUT/qa/*.jsonl dicts)."""
    per_type: Counter = Counter()
    per_scene: Counter = Counter()
    yes_no = {t: {"yes": 0, "no": 0} for t in YES_NO_TYPES}
    s = DatasetStats(answer_chars={t: _ints() for t in QA_TYPES})
    objects: dict[str, set[int]] = {}
    for r in records:
        kind = r["type"]
        per_type[kind] += 1
        per_scene[scene_key(r)] += 1
        s.answer_chars.setdefault(kind, _ints()).append(len(r["answer"]))
        objects.setdefault(frame_key(r), set()).update(referenced_gt_idx(r))
        t = r["target"]
        if kind in YES_NO_TYPES:
            yes_no[kind][answer_class(r)] += 1
        elif kind == "trajectory":
            s.path_waypoints.append(len(t["path_2d"]))
            s.path_length_m.append(_polyline_length(np.asarray(t["path_world"], float)))
            s.path_length_px.append(_polyline_length(np.asarray(t["path_2d"], float)))
        elif kind == "rearrangement":
            s.blockers_per_record.append(len(t["blockers"]))
    s.n_records = sum(per_type.values())
    s.per_type = {t: per_type.get(t, 0) for t in QA_TYPES} | {t: n for t, n in sorted(per_type.items())
                                                               if t not in QA_TYPES}
    s.per_scene = dict(sorted(per_scene.items()))
    s.yes_no = yes_no
    s.objects_per_frame = array("q", (len(v) for _, v in sorted(objects.items())))
    s.n_frames = len(objects)
    return s
