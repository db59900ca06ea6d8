"""Reading a dataset's question-answer records (`OUT/qa/*.jsonl`) and a predictions file, line by line."""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from bopask.errors import InputError

_RECORD_KEYS = frozenset(("id", "type", "image_size", "target"))


def qa_files(out: Path) -> list[Path]:
    """The record files of a dataset written by `generate`, in name order."""
    qa = Path(out) / "qa"
    files = sorted(qa.glob("*.jsonl")) if qa.is_dir() else []
    if not files:
        raise InputError("no question-answer records (expected qa/*.jsonl, as `bopask generate` writes)", out)
    return files


def iter_jsonl(path: Path) -> Iterator[tuple[int, Any]]:
    """(line number, parsed value) of each non-blank line of a UTF-8 JSONL file; a line that is not JSON
    raises InputError naming the file and the line."""
    with open(path, encoding="utf-8") as f:
        for lineno, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                value = json.loads(line)
            except json.JSONDecodeError as e:
                raise InputError(f"line {lineno}: not JSON ({e.msg})", path) from None
            yield lineno, value


def iter_records(out: Path) -> Iterator[dict[str, Any]]:
    """Every record of `out/qa/*.jsonl`; a malformed line raises InputError naming file and line."""
    for path in qa_files(out):
        for lineno, rec in iter_jsonl(path):
            if not isinstance(rec, dict) or not _RECORD_KEYS <= rec.keys():
                raise InputError(f"line {lineno}: not a question-answer record (needs id, type, "
                                 "image_size, target)", path)
            yield rec


def write_jsonl(path: Path, rows: Iterable[Any]) -> int:
    """Write each row as one JSON line (ASCII-escaped) to `path`, creating its folder; returns how many."""
    path.parent.mkdir(parents=True, exist_ok=True)
    n = 0
    with open(path, "w", encoding="utf-8") as f:
        for row in rows:
            f.write(json.dumps(row) + "\n")
            n += 1
    return n


def read_predictions(path: Path) -> tuple[dict[str, Any], dict[str, int]]:
    """Predictions `{"id", "prediction"}` by id (the last line wins), and counts of skipped lines.

    A torn last line of a killed run and other non-JSON lines are counted as `malformed`, not fatal;
    a file with lines but no readable prediction raises InputError.
    """
    preds: dict[str, Any] = {}
    stats = {"lines": 0, "malformed": 0, "duplicates": 0}
    try:
        f = open(path, encoding="utf-8", errors="replace")
    except OSError as e:
        raise InputError(f"unreadable predictions ({e.strerror or e})", path) from None
    with f:
        for line in f:
            if not line.strip():
                continue
            stats["lines"] += 1
            try:
                obj = json.loads(line)
            except json.JSONDecodeError:
                stats["malformed"] += 1
                continue
            if not isinstance(obj, dict) or not isinstance(obj.get("id"), str) or "prediction" not in obj:
                stats["malformed"] += 1
                continue
            if obj["id"] in preds:
                stats["duplicates"] += 1
            preds[obj["id"]] = obj["prediction"]
    if stats["lines"] and not preds:
        raise InputError('no prediction lines (expected JSONL lines {"id": ..., "prediction": ...})', path)
    return preds, stats
