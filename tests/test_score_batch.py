"""The batched answer reader (`batch_parse`) agrees exactly with the lenient per-answer parsers."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bopask.answers.batch_parse import _fast_grasp, _fast_points, read_labels, read_point_answers
from bopask.answers.dialects import DIALECTS
from bopask.answers.formats import POINT_TYPES, STYLES, format_answer
from bopask.answers.parse import parse_answer, parse_grasp_published, parse_yes_no

SIZES = ((1280, 720), (200, 100))
_coord = st.floats(-50, 1400, allow_nan=False)


@st.composite
def answers(draw):
    """(type, text, size, dialect): a written answer (any style and dialect, maybe mutated) or noise."""
    t = draw(st.sampled_from(POINT_TYPES))
    size = draw(st.sampled_from(SIZES))
    dialect = draw(st.sampled_from(DIALECTS))
    k = {"pose": 8, "grasp": 5}.get(t, draw(st.integers(0, 6)))
    pts = np.array(draw(st.lists(st.tuples(_coord, _coord), min_size=k, max_size=k)), dtype=float).reshape(-1, 2)
    text = format_answer(t, pts, size, draw(st.sampled_from(DIALECTS)) if draw(st.booleans()) else dialect,
                         draw(st.sampled_from(STYLES)))
    for _ in range(draw(st.integers(0, 2))):
        i = draw(st.integers(0, len(text)))
        op = draw(st.sampled_from(["insert", "delete", "sign", "huge"]))
        if op == "insert":
            text = text[:i] + draw(st.text(alphabet="[](),.:-+e0123456789<>=/xy\"' `", max_size=3)) + text[i:]
        elif op == "delete":
            text = text[:i] + text[i + draw(st.integers(1, 4)):]
        elif op == "sign":
            text = text.replace("=", "=-", 1) if draw(st.booleans()) else text.replace("[", "[-", 1)
        else:
            text = text.replace("1", "1" + "0" * 400, 1)
    return t, draw(st.one_of(st.just(text), st.text(max_size=40), st.none())), size, dialect


def _same(a, b):
    return (a is None and b is None) or (a is not None and b is not None and np.array_equal(a, b))


@pytest.mark.slow
@settings(max_examples=400, deadline=None)
@given(st.lists(answers(), min_size=1, max_size=8))
def test_batch_reader_matches_the_lenient_parsers(batch):
    for t in POINT_TYPES:
        items = [b for b in batch if b[0] == t]
        if not items:
            continue
        _, texts, sizes, dialects = zip(*items, strict=True)
        got, pub = read_point_answers(t, list(texts), list(sizes), list(dialects))
        for i, (text, size, dialect) in enumerate(zip(texts, sizes, dialects, strict=True)):
            want = parse_answer(t, text, size, dialect)
            assert bool(got.valid[i]) == want.valid, text
            assert _same(got.of(i), want.points), text
            if t == "grasp":
                assert _same(pub.of(i), parse_grasp_published(text, size, dialect)), text


def test_answers_without_a_digit_read_as_the_lenient_parsers_read_them():
    texts = ["-", "", "[]", "[ ]", "Blockers: []", "none", "I'm sorry, I can't help.", "<points>Grasp center</points>",
             "```json\n[]\n```", "(\u0663, \u0664) [\u0661, \u0662]"]  # the last: Arabic-Indic digits
    for t in POINT_TYPES:
        got, pub = read_point_answers(t, texts, [(64, 48)] * len(texts), ["pixel"] * len(texts))
        for i, text in enumerate(texts):
            want = parse_answer(t, text, (64, 48), "pixel")
            assert bool(got.valid[i]) == want.valid and _same(got.of(i), want.points), (t, text)
            if t == "grasp":
                assert _same(pub.of(i), parse_grasp_published(text, (64, 48), "pixel")), text


def test_fast_paths_take_well_formed_answers():
    g = np.array([[677, 349], [693, 367], [664, 332], [704, 407], [674, 370]], dtype=float)
    for dialect in DIALECTS:
        yx = dialect.endswith("-yx")
        for style in STYLES:
            assert _fast_grasp(format_answer("grasp", g, (1280, 720), dialect, style), yx) is not None
            for t in ("pose", "trajectory", "rearrangement"):
                assert _fast_points(format_answer(t, np.tile(g, (2, 1))[:8], (1280, 720), dialect, style), yx)
    assert _fast_grasp(format_answer("grasp", g - [700, 0], (1280, 720)), False) is None  # signed: published differs
    assert _fast_points("<think>(1, 2)</think>(3, 4)", False) is None


def test_labels_are_read_once_per_text():
    texts = ["Yes", "No, it is not.", "Yes", None, 42, "maybe", "Yes"]
    assert read_labels(texts) == [parse_yes_no(x) for x in texts]
