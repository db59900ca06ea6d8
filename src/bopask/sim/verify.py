"""Executable labels: a grasp or trajectory record is kept only when, in MuJoCo on the scene it was asked
on, both its planned target (the planner's grasp, or its path) and its answer as written (lifted from its
2D points, as a model answering exactly like the label would be executed) succeed.

Used by `generate --verify-sim` (per work unit, on the layouts just built) and by `bopask verify OUT`
(on a written dataset). Deterministic: the same records give the same verdicts.
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from bopask.answers.records import iter_records
from bopask.errors import InputError
from bopask.io.atomic import atomic_write_text
from bopask.io.bop import BopDataset
from bopask.qa.generate import record_line
from bopask.scale.shards import rewrite_type
from bopask.sim.answers import EXECUTED_TYPES, RecordScenes, bop_root_of, execute_record, read_manifest
from bopask.sim.config import SimConfig


@dataclass(frozen=True)
class Verdict:
    """One record's verification: its planned target and its written answer executed."""

    id: str
    type: str
    planned: bool
    answer: bool
    reason: str  # why the answer failed ("" when it succeeded)

    @property
    def ok(self) -> bool:
        return self.planned and self.answer


def verify_record(rec: dict, scenes: RecordScenes) -> Verdict:
    """Execute the record's planned target and its own answer text on its scene."""
    o = execute_record(rec, rec["answer"], scenes, reference=True)
    return Verdict(rec["id"], rec["type"], bool(o.planned), o.success,
                   o.reason if not o.success else ("" if o.planned else "planned target failed"))


def verify_records(records: list[dict], scenes: RecordScenes) -> tuple[list[dict], list[Verdict]]:
    """(the records to keep, in order, and the verdict of every executed one): records of other types are
    kept unchecked; a grasp or trajectory record is kept when its verdict is ok."""
    kept, verdicts = [], []
    for r in records:
        if r["type"] not in EXECUTED_TYPES:
            kept.append(r)
            continue
        v = verify_record(r, scenes)
        verdicts.append(v)
        if v.ok:
            kept.append(r)
    return kept, verdicts


def verification_summary(verdicts: list[Verdict]) -> dict:
    """Per executed type: records checked, dropped, the dropped share (0–1) and why; and overall."""
    def block(vs: list[Verdict]) -> dict:
        dropped = [v for v in vs if not v.ok]
        return {"checked": len(vs), "dropped": len(dropped),
                "dropped_share": len(dropped) / len(vs) if vs else 0.0,
                "planned_failed": sum(not v.planned for v in vs),
                "answer_failed": sum(not v.answer for v in vs),
                "reasons": dict(sorted(Counter((v.reason or "planned target failed").split(":")[0]
                                               for v in dropped).items()))}
    return block(verdicts) | {t: block([v for v in verdicts if v.type == t]) for t in EXECUTED_TYPES}


def verify_dataset(out: Path, bop_root: Path | None = None, mark: bool = False, progress: bool = False,
                   cfg: SimConfig | None = None) -> dict:
    """Verify every grasp and trajectory record of dataset OUT (see the module doc) and rewrite
    OUT/qa's grasp and trajectory shards: without the records that fail, or with `mark`, keeping them
    with `target.executed` = {"planned", "answer"} (bools). The summary (`verification_summary`) goes
    into OUT/manifest.json under "verification" (and its counts follow what was dropped); returns it."""
    manifest = read_manifest(out)
    if not manifest:
        raise InputError("no manifest.json: not a dataset written by generate", out)
    scenes = RecordScenes(BopDataset(bop_root_of(out, manifest, bop_root)), manifest, cfg or SimConfig())
    records: dict[str, list[dict]] = {t: [] for t in EXECUTED_TYPES}
    for r in iter_records(out, EXECUTED_TYPES):
        records[r["type"]].append(r)
    verdicts: dict[str, Verdict] = {}
    todo = [r for rs in records.values() for r in rs]
    for r in tqdm(todo, desc="verify", unit="record", file=sys.stderr, disable=not progress):
        verdicts[r["id"]] = verify_record(r, scenes)
    size = int(manifest.get("config", {}).get("shard_size") or 100_000)
    for t, rs in records.items():
        if mark:
            kept = [r | {"target": r["target"] | {"executed": {"planned": verdicts[r["id"]].planned,
                                                               "answer": verdicts[r["id"]].answer}}} for r in rs]
        else:
            kept = [r for r in rs if verdicts[r["id"]].ok]
        # the type's shards cut anew, so that each still holds `size` records (but its last)
        index = rewrite_type(out / "qa", t, (record_line(r) for r in kept), size)
        manifest["counts"][t] = len(kept)
        if "shards" in manifest:
            manifest["shards"] = [e for e in manifest["shards"] if e["type"] != t] + index
            manifest["files"][t] = [e["file"] for e in index]
    summary = verification_summary(list(verdicts.values())) | {"mode": "mark" if mark else "drop"}
    manifest["records"] = sum(manifest["counts"].values())
    manifest["verification"] = summary
    atomic_write_text(out / "manifest.json", json.dumps(manifest, indent=1) + "\n")
    return summary
