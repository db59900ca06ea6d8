"""Reading a dataset's question-answer records (`OUT/qa/*.jsonl`) and a predictions file, line by line."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Container, Iterable, Iterator
from contextlib import contextmanager
from itertools import chain
from pathlib import Path
from typing import IO, Any

import numpy as np
import orjson

from bopask.answers.formats import GRASP_KEYS, QA_TYPES
from bopask.errors import InputError
from bopask.io.images import json_numbers
from bopask.scale.shards import SHARD_RE, record_files

_RECORD_KEYS = frozenset(("id", "type", "image_size", "target"))
# Optional record keys and the JSON type each must have when present.
_OPTIONAL = {"question": str, "answer": str, "image": str, "dataset": str, "split": str, "scene_id": int, "im_id": int}


class _Absent:
    """The type of `_ABSENT`, what `rec.get` gives for an optional key that is not there."""


_ABSENT = _Absent()
_OPTIONAL_KEYS = tuple(_OPTIONAL)
_ABSENTS = (_ABSENT,) * len(_OPTIONAL)
# per optional key, the types that pass at once: its JSON type, or absent
_PASSING = tuple(frozenset((kind, _Absent)) for kind in _OPTIONAL.values())
_LIST, _PAIR, _PLAIN_NUMBERS = frozenset((list,)), frozenset((2,)), frozenset((int, float))


def loads_json(text: str) -> Any:
    """One JSON value, as `json.loads` reads it (raising its errors), ~3x faster through orjson.

    What orjson refuses and json reads (NaN, Infinity, 1e400, lone surrogates) goes to json. Integers
    beyond 64 bits are the one difference: orjson reads them as floats (no record field holds one).
    """
    try:
        return orjson.loads(text)
    except orjson.JSONDecodeError:
        return json.loads(text)


def qa_files(out: Path) -> list[Path]:
    """The record files of a dataset written by `generate` in stream order: per type (in QA_TYPES order) its
    `<type>.jsonl` or its `<type>-NNNNN.jsonl` shards by number."""
    qa = Path(out) / "qa"
    files = record_files(qa, QA_TYPES) if qa.is_dir() else []
    if not files:
        raise InputError("no question-answer records (expected qa/*.jsonl, as `bopask generate` writes)", out)
    return files


def iter_jsonl(path: Path) -> Iterator[tuple[int, Any]]:
    """(line number, parsed value) of each non-blank line of a UTF-8 JSONL file (a leading BOM allowed); a
    file that cannot be read, or a line that is not UTF-8 or not JSON, raises InputError naming the file."""
    lineno = 0
    try:
        with open(path, encoding="utf-8-sig") as f:
            for lineno, line in enumerate(f, 1):
                if not line.strip():
                    continue
                try:
                    value = loads_json(line)
                except json.JSONDecodeError as e:
                    raise InputError(f"line {lineno}: not JSON ({e.msg})", path) from None
                except RecursionError:
                    raise InputError(f"line {lineno}: not JSON (nested too deeply)", path) from None
                yield lineno, value
    except UnicodeDecodeError:
        raise InputError(f"line {lineno + 1}: not UTF-8 text", path) from None
    except OSError as e:
        raise InputError(f"unreadable ({e.strerror or e})", path) from None


def _all_pairs(raw: list) -> bool:
    """Whether every item of raw is a list of two (type and length sets are built in C: a million records
    pass by here)."""
    if {*map(type, raw)} <= _LIST:
        return {*map(len, raw)} <= _PAIR
    return all(isinstance(p, list) and len(p) == 2 for p in raw)


def _all_finite(flat: list) -> bool:
    """Whether every number is finite: a sum of finite numbers is finite unless it overflows, and only
    then (or on a non-finite sum) is each number looked at."""
    try:
        if math.isfinite(sum(flat)):
            return True
    except OverflowError:
        pass
    return all(math.isfinite(v) for v in flat)


def _points_problem(raw: object, n: int | None, min_n: int = 1) -> str | None:
    """What is wrong with `raw` as a list of [u, v] points [px] (exactly `n`, or at least `min_n`), or None."""
    if not isinstance(raw, list) or not _all_pairs(raw):
        return "must be a list of [u, v] points"
    if (n is not None and len(raw) != n) or len(raw) < min_n:
        return f"holds {len(raw)} points, expected {n if n is not None else f'at least {min_n}'}"
    flat = list(chain.from_iterable(raw))
    # plain numbers are checked here, anything else by json_numbers (which names it)
    if not {*map(type, flat)} <= _PLAIN_NUMBERS:
        try:
            flat = json_numbers(raw, 2 * len(raw)).tolist()
        except ValueError as e:
            return str(e)
    return None if _all_finite(flat) else "holds a non-finite coordinate"


def _target_problem(qa_type: str, tg: dict) -> str | None:
    """What is wrong with a record's `target` for the keys its type's scoring, export and overlays read."""
    if qa_type == "pose":
        return _points_problem(tg.get("corners_2d"), 8) and f"corners_2d {_points_problem(tg.get('corners_2d'), 8)}"
    if qa_type == "grasp":
        p2 = tg.get("points_2d")
        if not isinstance(p2, dict) or not all(k in p2 for k in GRASP_KEYS):
            return f"points_2d must map {', '.join(GRASP_KEYS)} to [u, v]"
        bad = _points_problem([p2[k] for k in GRASP_KEYS], 5)
        return bad and f"points_2d {bad}"
    if qa_type == "trajectory":
        bad = _points_problem(tg.get("path_2d"), None, 1)
        return bad and f"path_2d {bad}"
    if qa_type == "rearrangement":
        bl = tg.get("blockers")
        if not isinstance(bl, list) or not all(isinstance(b, dict) and isinstance(b.get("mask_rle"), dict)
                                               and {"size", "counts"} <= b["mask_rle"].keys() for b in bl):
            return "blockers must be a list of {point_2d, mask_rle: {size, counts}}"
        bad = _points_problem([b.get("point_2d") for b in bl], None, 0)
        return bad and f"blockers' point_2d {bad}"
    return None if isinstance(tg.get("label"), bool) else f"label must be true or false, got {tg.get('label')!r}"


def record_problem(rec: dict) -> str | None:
    """What makes `rec` (holding _RECORD_KEYS) unusable as SPEC's question-answer record, or None."""
    if not isinstance(rec["id"], str) or not rec["id"]:
        return f"id must be a non-empty string, got {rec['id']!r}"
    if rec["type"] not in QA_TYPES:
        return f"record {rec['id']!r}: unknown type {rec['type']!r}; types: {', '.join(QA_TYPES)}"
    wh = rec["image_size"]
    plain = type(wh) is list and len(wh) == 2 and type(wh[0]) is int and type(wh[1]) is int  # as JSON gives it
    if not (plain and wh[0] > 0 and wh[1] > 0) and not (
            isinstance(wh, list) and len(wh) == 2 and all(isinstance(v, int) and not isinstance(v, bool) and v > 0
                                                          for v in wh)):
        return f"record {rec['id']!r}: image_size must be [W, H] in positive pixels, got {wh!r}"
    # one C-level pass over the optional keys' types; the key-by-key check below only when one is not plain
    if not all(map(frozenset.__contains__, _PASSING, map(type, map(rec.get, _OPTIONAL_KEYS, _ABSENTS)))):
        for key, kind in _OPTIONAL.items():
            if key in rec and (not isinstance(rec[key], kind) or isinstance(rec[key], bool)):
                return f"record {rec['id']!r}: {key} must be a {kind.__name__}, got {rec[key]!r}"
    if not isinstance(rec["target"], dict):
        return f"record {rec['id']!r}: target must be an object"
    bad = _target_problem(rec["type"], rec["target"])
    return bad and f"record {rec['id']!r}: target {bad}"


def _record_lines(out: Path, types: Iterable[str] | None = None) -> Iterator[tuple[Path, int, Any]]:
    """(file, line or item number, parsed value) of a dataset's records: `out/qa/*.jsonl` one file at a time in
    `qa_files` order (only the files of `types`, when given), or the files of a folder in BOP-Ask's evaluation
    layout (`bopask.answers.eval_layout`)."""
    from bopask.answers.eval_layout import eval_layout_files, eval_layout_records

    if eval_layout_files(out):
        yield from eval_layout_records(out)
        return
    wanted = None if types is None else set(types)
    for path in qa_files(out):
        m = SHARD_RE.match(path.name)
        if wanted is not None and (m["type"] if m else path.stem) not in wanted:
            continue
        if not path.is_file():
            raise InputError("not a file", path)
        for lineno, rec in iter_jsonl(path):
            yield path, lineno, rec


def iter_records(out: Path, types: Iterable[str] | None = None) -> Iterator[dict[str, Any]]:
    """Every record of `out/qa/*.jsonl` (or of a folder in BOP-Ask's evaluation layout), of `types` only when
    given, streamed; a malformed line or a record id given twice raises InputError naming file and line."""
    return (rec for _, rec in iter_records_in_files(out, types))


def iter_records_in_files(out: Path, types: Iterable[str] | None = None) -> Iterator[tuple[Path, dict[str, Any]]]:
    """(file, record) of every record, as `iter_records`."""
    seen = _SeenIds(lambda: _record_lines(out, types))
    wanted = None if types is None else set(types)
    for path, lineno, rec in _record_lines(out, types):
        if not isinstance(rec, dict) or not _RECORD_KEYS <= rec.keys():
            raise InputError(f"line {lineno}: not a question-answer record (needs id, type, "
                             "image_size, target)", path)
        bad = record_problem(rec)
        if bad is not None:
            raise InputError(f"line {lineno}: {bad}", path)
        seen.add(rec["id"], path, lineno)
        if wanted is None or rec["type"] in wanted:
            yield path, rec
    seen.check()


class _SeenIds:
    """The duplicate-id check of a record stream in ~8 bytes per id, not a set of every id string.

    The ids of the last `batch` records are kept as strings (a repeat among them is found at once); then their
    64-bit hashes join sorted runs of all earlier hashes (merged as a binary counter, so log2(n / batch) runs
    at most), where a repeat is found up to `batch` records late. A hash hit is confirmed by reading the stream
    again up to that record (64-bit hashes of a million ids collide with odds ~1e-7, a real repeat costs the
    rereading), so only a true repeat raises. lines: a new pass over the stream's (file, line, record);
    batch and hash_bits (≤ 64) other than the defaults make repeats across batches and colliding hashes
    common, to see them handled."""

    def __init__(self, lines: Callable[[], Iterator[tuple[Path, int, Any]]], batch: int = 16_384,
                 hash_bits: int = 64) -> None:
        self.lines, self.size, self.mask = lines, batch, (1 << hash_bits) - 1 if hash_bits < 64 else -1
        self.batch: dict[str, tuple[Path, int]] = {}  # id → where it was read
        self.runs: list[np.ndarray] = []  # sorted int64 hashes, longest first

    def add(self, rid: str, path: Path, lineno: int) -> None:
        """A record id read at (path, lineno); InputError when it appeared before."""
        if rid in self.batch:
            raise InputError(f"line {lineno}: record id {rid!r} appears twice", path)
        self.batch[rid] = (path, lineno)
        if len(self.batch) >= self.size:
            self.check()

    def check(self) -> None:
        """Move the batch into the runs, raising InputError at its first id that an earlier batch holds."""
        if not self.batch:
            return
        ids = list(self.batch)
        h = np.fromiter(map(hash, ids), dtype=np.int64, count=len(ids)) & self.mask
        hit = np.zeros(len(ids), dtype=bool)
        for run in self.runs:
            at = np.minimum(np.searchsorted(run, h), len(run) - 1)
            hit |= run[at] == h
        for i in np.flatnonzero(hit).tolist():  # in stream order: the first true repeat is reported
            path, lineno = self.batch[ids[i]]
            if self._read_before(ids[i], path, lineno):
                raise InputError(f"line {lineno}: record id {ids[i]!r} appears twice", path)
        self.batch.clear()
        self.runs.append(np.sort(h))
        while len(self.runs) > 1 and len(self.runs[-1]) >= len(self.runs[-2]):
            last = self.runs.pop()
            self.runs[-1] = np.sort(np.concatenate([self.runs[-1], last]))

    def _read_before(self, rid: str, path: Path, lineno: int) -> bool:
        """Whether a record before (path, lineno) of the stream has id rid."""
        for p, n, rec in self.lines():
            if (p, n) == (path, lineno):
                return False
            if isinstance(rec, dict) and rec.get("id") == rid:
                return True
        return False


class JsonlSink:
    """Rows written as JSON lines (ASCII-escaped) to an open file; `n` so far."""

    def __init__(self, f: IO[str]) -> None:
        self.f, self.n = f, 0

    def write(self, rows: Iterable[Any]) -> None:
        """Append each row as one line."""
        for row in rows:
            self.f.write(json.dumps(row) + "\n")
            self.n += 1


@contextmanager
def jsonl_writer(path: Path) -> Iterator[JsonlSink]:
    """A JSONL file at `path` (its folder created) written meanwhile, whole or not at all: through a temporary
    file renamed when the block ends without an exception."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.is_dir():
        raise InputError("is a folder, not a file to write", path)
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            yield JsonlSink(f)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_jsonl(path: Path, rows: Iterable[Any]) -> int:
    """Write each row as one JSON line (ASCII-escaped) to `path`, creating its folder, whole or not at all
    (`jsonl_writer`); returns how many."""
    with jsonl_writer(path) as sink:
        sink.write(rows)
    return sink.n


def read_predictions(path: Path, keep: Container[str] | None = None) -> tuple[dict[str, Any], dict[str, int]]:
    """Predictions `{"id", "prediction"}` by id (the last line wins; only the ids in `keep` when given), and
    counts of skipped lines (`duplicates`: among the ids kept).

    A torn last line of a killed run and other non-JSON lines are counted as `malformed`, not fatal;
    an empty file, or one with lines but no readable prediction, raises InputError.
    """
    preds: dict[str, Any] = {}
    readable = 0
    stats = {"lines": 0, "malformed": 0, "duplicates": 0}
    try:
        f = open(path, encoding="utf-8-sig", errors="replace")
    except OSError as e:
        raise InputError(f"unreadable predictions ({e.strerror or e})", path) from None
    with f:
        for line in f:
            if not line.strip():
                continue
            stats["lines"] += 1
            try:
                obj = loads_json(line)
            except (json.JSONDecodeError, RecursionError):
                stats["malformed"] += 1
                continue
            if not isinstance(obj, dict) or not isinstance(obj.get("id"), str) or "prediction" not in obj:
                stats["malformed"] += 1
                continue
            readable += 1
            if keep is not None and obj["id"] not in keep:
                continue
            if obj["id"] in preds:
                stats["duplicates"] += 1
            preds[obj["id"]] = obj["prediction"]
    if not stats["lines"]:
        raise InputError('empty: no prediction lines (expected JSONL lines {"id": ..., "prediction": ...})', path)
    if not readable:
        raise InputError('no prediction lines (expected JSONL lines {"id": ..., "prediction": ...})', path)
    return preds, stats
