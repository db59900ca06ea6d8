"""Reading all answers of one question type at once, with the results of `bopask.answers.parse` answer by answer.

Well-formed answers take an exact-format fast path: the paper's `<points x= y=>` tags, the five labelled
grasp points of either style, or (text without `<` or a code fence, which `clean_text` leaves as it is)
the bare `[x, y]` / `(x, y)` pairs the lenient reader would take. Their numbers are converted to pixels
in one numpy pass per type; every other answer goes through the lenient parsers. Why the fast paths
agree with the lenient reader is stated at each pattern.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import chain

import numpy as np

from bopask.answers.dialects import base_of, full_scale
from bopask.answers.formats import GRASP_LABELS
from bopask.answers.parse import EMPTY_LIST_RE, PAIR_RE, parse_answer, parse_grasp_published, parse_yes_no

# Bounded digits: a fast-path number is always finite, as the lenient reader's `_finite` requires.
_N = r"-?\d{1,12}(?:\.\d{1,12})?"
_U = r"\d{1,12}(?:\.\d{1,12})?"
# A text made only of `<points x=.. y=..>body</points>` tags: `clean_text` keeps it (no think, answer or
# code tags, no fence), each tag's attributes hold one named point, and bodies cannot hide another tag.
_PAPER = {yx: re.compile(r"(?:<points " + (f"y={_N} x={_N}" if yx else f"x={_N} y={_N}") + r">[^<`]*</points>)+")
          for yx in (False, True)}
_TAG = {yx: re.compile(r"<points " + (f"y=({_N}) x=({_N})" if yx else f"x=({_N}) y=({_N})") + ">")
        for yx in (False, True)}
# The five grasp labels in order with unsigned numbers: the lenient and the published reader both take
# exactly these points (by tag label, named; or by `Label: [x, y]`, in the dialect's order).
_GRASP_PAPER = {yx: re.compile("".join(f"<points {'y' if yx else 'x'}=({_U}) {'x' if yx else 'y'}=({_U})>{lab}</points>"
                                       for lab in GRASP_LABELS)) for yx in (False, True)}
_DIGIT = re.compile(r"\d")  # as the readers' numbers match it (Unicode digits too)
_NO_POINTS = np.zeros((0, 2))
_GRASP_LIST = re.compile(", ".join(lab + r": \[(" + _U + "), (" + _U + r")\]" for lab in GRASP_LABELS))


@dataclass
class PointAnswers:
    """Answers of one type read as points: answer i holds `points[offsets[i]:offsets[i] + counts[i]]`
    (M, 2) [px] (u, v), or none at all (counts[i] = -1, a grasp that did not parse); `valid` (n,) bool."""

    points: np.ndarray
    offsets: np.ndarray
    counts: np.ndarray
    valid: np.ndarray

    def of(self, i: int) -> np.ndarray | None:
        """Answer i's points (k, 2) [px], or None."""
        k = int(self.counts[i])
        return None if k < 0 else self.points[self.offsets[i]:self.offsets[i] + k]


def _fast_points(text: object, yx: bool) -> tuple[list[tuple[str, str]], bool] | None:
    """(written (x, y) or bare pairs, swap?) of a point answer the fast path reads, else None."""
    if not isinstance(text, str) or "```" in text:
        return None
    if "<" in text:
        if _PAPER[yx].fullmatch(text) is None:
            return None
        pairs = _TAG[yx].findall(text)
        return ([(x, y) for y, x in pairs] if yx else pairs), False
    pairs = PAIR_RE.findall(text)
    return (pairs, yx) if pairs else None


def _fast_grasp(text: object, yx: bool) -> tuple[list[str], bool] | None:
    """(10 numbers x0 y0 … as written, swap?) of a well-formed grasp answer, else None."""
    if not isinstance(text, str):
        return None
    if text.startswith("<"):
        m = _GRASP_PAPER[yx].fullmatch(text)
        if m is None:
            return None
        g = m.groups()
        return ([v for i in range(0, 10, 2) for v in (g[i + 1], g[i])] if yx else list(g)), False
    m = _GRASP_LIST.fullmatch(text)
    return (list(m.groups()), yx) if m is not None else None


def _scale(size: tuple[int, int], dialect: str) -> tuple[float, float]:
    """Pixels per written unit (x, y), as `dialects.to_pixels` computes them."""
    sx, sy = full_scale(dialect, size)
    return size[0] / sx, size[1] / sy


def read_point_answers(qa_type: str, texts: Sequence[object], sizes: Sequence[tuple[int, int]],
                       dialects: Sequence[str]) -> tuple[PointAnswers, PointAnswers | None]:
    """Every answer of a point type (pose, grasp, trajectory, rearrangement) as `parse_answer` reads it,
    and for grasp also as `parse_grasp_published` does (else None). sizes: (W, H) [px] per answer."""
    grasp = qa_type == "grasp"
    scales: dict[tuple[tuple[int, int], str], tuple[float, float]] = {}
    fast_idx, fast_nums, fast_swap, fast_scale = [], [], [], []
    slow: dict[int, np.ndarray | None] = {}
    slow_valid: dict[int, bool] = {}
    slow_pub: dict[int, np.ndarray | None] = {}
    for i, (text, size, dialect) in enumerate(zip(texts, sizes, dialects, strict=True)):
        yx = dialect.endswith("-yx")
        got = _fast_grasp(text, yx) if grasp else _fast_points(text, yx)
        if got is None and isinstance(text, str) and _DIGIT.search(text) is None and (
                qa_type != "rearrangement" or "[" not in text):
            # every point pattern needs a digit: nothing to read (nor an empty list `[]`, which needs a bracket)
            slow[i], slow_valid[i] = None if grasp else _NO_POINTS, False
            if grasp:
                slow_pub[i] = None
            continue
        if got is None:
            p = parse_answer(qa_type, text, size, dialect)
            slow[i], slow_valid[i] = p.points, p.valid
            if grasp:
                slow_pub[i] = parse_grasp_published(text, size, dialect)
            continue
        sc = scales.get((size, dialect))
        if sc is None:
            sc = scales[(size, dialect)] = _scale(size, base_of(dialect)[0])
        fast_idx.append(i)
        fast_nums.append(got[0])
        fast_swap.append(got[1])
        fast_scale.append(sc)
    if grasp:
        lens = np.full(len(fast_nums), 5, dtype=np.int64)
        flat = chain.from_iterable(fast_nums)
    else:
        lens = np.fromiter(map(len, fast_nums), dtype=np.int64, count=len(fast_nums))
        flat = chain.from_iterable(chain.from_iterable(fast_nums))
    a = np.fromiter(map(float, flat), dtype=np.float64).reshape(-1, 2)
    owner = np.repeat(np.arange(len(lens)), lens)
    ok = np.isfinite(a).all(axis=1)
    if not ok.all():  # the lenient reader drops a pair with a non-finite number (never in a grasp fast path)
        a, owner = a[ok], owner[ok]
        lens = np.bincount(owner, minlength=len(lens))
    swap = np.asarray(fast_swap, dtype=bool)[owner]
    a[swap] = a[swap][:, ::-1]
    a = a * np.asarray(fast_scale, dtype=np.float64).reshape(-1, 2)[owner]
    fast = np.asarray(fast_idx, dtype=np.int64)
    answers = _assemble(len(texts), fast, lens, a, slow)
    v = answers.valid
    v[fast] = _fast_valid(qa_type, [texts[i] for i in fast], lens)
    for i, ok_i in slow_valid.items():
        v[i] = ok_i
    if not grasp:
        return answers, None
    # a well-formed grasp reads the same both ways; the published validity is "the center parsed"
    return answers, _assemble(len(texts), fast, lens, a, slow_pub)


def _assemble(n: int, fast: np.ndarray, lens: np.ndarray, a: np.ndarray,
              slow: dict[int, np.ndarray | None]) -> PointAnswers:
    """One PointAnswers from the fast answers' points `a` (in answer order, `lens` each) and the slow ones."""
    counts = np.full(n, -1, dtype=np.int64)
    counts[fast] = lens
    for i, p in slow.items():
        counts[i] = -1 if p is None else len(p)
    k = np.maximum(counts, 0)
    offsets = np.concatenate([[0], np.cumsum(k)[:-1]]).astype(np.int64)
    points = np.empty((int(k.sum()), 2))
    starts = np.cumsum(lens) - lens
    rows = np.repeat(offsets[fast] - starts, lens) + np.arange(len(a))
    points[rows] = a
    for i, p in slow.items():
        if p is not None:
            points[offsets[i]:offsets[i] + len(p)] = p
    return PointAnswers(points, offsets, counts, counts >= 0)


def _fast_valid(qa_type: str, texts: list[object], counts: np.ndarray) -> np.ndarray:
    """`parse_answer`'s validity of fast-path answers from their point counts."""
    if qa_type == "pose":
        return counts == 8
    if qa_type == "grasp":
        return counts == 5
    if qa_type == "trajectory":
        return counts >= 2
    # a fast-path rearrangement text is its own clean text: an explicit empty list counts as valid
    empty = [c == 0 and EMPTY_LIST_RE.search(t) is not None for c, t in zip(counts.tolist(), texts, strict=True)]
    return (counts >= 1) | np.asarray(empty, dtype=bool)


_UNSEEN = object()


def read_labels(texts: Sequence[object]) -> list[bool | None]:
    """`parse_yes_no` of every answer; the same text is read once."""
    seen: dict[str, bool | None] = {}
    out = []
    for text in texts:
        if isinstance(text, str):
            label = seen.get(text, _UNSEEN)
            if label is _UNSEEN:
                label = seen[text] = parse_yes_no(text)
        else:
            label = parse_yes_no(text)
        out.append(label)
    return out
