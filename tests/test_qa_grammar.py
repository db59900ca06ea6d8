"""Wording: paraphrase grammar, fixed format/bounds clauses, descriptions, and the LLM paraphraser
against a loopback server."""

from __future__ import annotations

import json
import threading
from http.server import BaseHTTPRequestHandler, HTTPServer
from pathlib import Path

import numpy as np
import pytest

from bopask.qa.descriptions import load_descriptions
from bopask.qa.grammar import TEMPLATES, compose, question_body, restyle
from bopask.qa.paraphrase import LlmParaphraser
from bopask.score.dialects import detect_dialect
from bopask.score.formats import QA_TYPES

SLOTS = {"pose": {"obj": "the can of corn"}, "grasp": {"obj": "the can of corn"},
         "rearrangement": {"obj": "the can of corn"},
         "trajectory": {"src": "the can of corn", "dst": "the box of raisins"},
         "spatial": {"a": "the can of corn", "b": "the box of raisins", "rel": "left_of"},
         "depth": {"a": "the can of corn", "b": "the box of raisins", "rel": "farther"}}


@pytest.mark.parametrize("qtype", QA_TYPES)
def test_at_least_20_templates_and_varied_wording(qtype: str) -> None:
    assert len(set(TEMPLATES[qtype])) >= 20
    rng = np.random.default_rng(0)
    bodies = {question_body(qtype, rng, **SLOTS[qtype]) for _ in range(400)}
    assert len(bodies) >= 30  # templates × synonyms
    for b in bodies:
        assert b[0].isupper() and "{" not in b and "[" not in b.split(":")[0]
        for v in SLOTS[qtype].values():
            if v.startswith("the "):
                assert v in b
    starts = {b.split()[0] for b in bodies}
    assert len(starts) >= 8  # verb-first, object-first, question-first orders


@pytest.mark.parametrize("qtype", ["pose", "grasp", "trajectory", "rearrangement"])
def test_point_questions_state_bounds_and_restyle(qtype: str) -> None:
    q = compose("Find it.", qtype, (1280, 720), "paper", "pixel")
    assert "x coordinate should be between (0, 1280) and y coordinate should be between (0, 720)" in q
    assert detect_dialect(q, (1280, 720)) == "pixel"
    for dialect in ("normalized", "per-mille", "percent-yx"):
        q2 = restyle(q, qtype, (1280, 720), ("paper", "pixel"), ("list", dialect))
        assert q2.startswith("Find it. ") and detect_dialect(q2, (1280, 720)) == dialect
        assert restyle(q2, qtype, (1280, 720), ("list", dialect), ("paper", "pixel")) == q
    with pytest.raises(ValueError):
        restyle(q, qtype, (1280, 720), ("list", "pixel"), ("paper", "pixel"))


def test_builtin_tables_and_override(tmp_path: Path) -> None:
    sizes = {"hope": 28, "ycbv": 21, "lm": 15}
    for name, n in sizes.items():
        t = load_descriptions(name)
        assert sorted(t.objects) == list(range(1, n + 1))
        assert all(len(d) >= 2 for d in t.objects.values())
    assert load_descriptions("lmo").objects[1][0] == "ape"
    assert load_descriptions("hope").objects[18][-1] == "cylindrical container of grated Parmesan cheese"
    assert load_descriptions("tless").of(5)[0] == "textureless industrial part number 5"
    assert load_descriptions("unknown_ds").of(3) == ("object 3", "object number 3")
    p = tmp_path / "d.json"
    p.write_text(json.dumps({"1": ["The plush monkey.", "a brown toy monkey"], "9": "rubber duck"}))
    t = load_descriptions("lmo", override=p)
    assert t.of(1) == ("plush monkey", "brown toy monkey") and t.of(9) == ("rubber duck",)
    assert t.of(5)[0] == "watering can"


def test_synthetic_objects_json(tmp_path: Path) -> None:
    (tmp_path / "objects.json").write_text(json.dumps(
        {"4": {"name": "soup can", "short": "the red soup can", "long": "a red tin can of tomato soup"}}))
    t = load_descriptions("synth", models_dir=tmp_path)
    assert t.of(4) == ("soup can", "red soup can", "red tin can of tomato soup")


class _Handler(BaseHTTPRequestHandler):
    calls: list[dict] = []
    reply = "Could you tell me where the can of corn is, by its box corners?"

    def do_POST(self) -> None:  # noqa: N802 (http.server API)
        body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
        type(self).calls.append(body)
        out = json.dumps({"choices": [{"message": {"role": "assistant", "content": type(self).reply}}]}).encode()
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(out)))
        self.end_headers()
        self.wfile.write(out)

    def log_message(self, *args: object) -> None:
        pass


@pytest.fixture()
def llm_server():
    srv = HTTPServer(("127.0.0.1", 0), _Handler)
    th = threading.Thread(target=srv.serve_forever, daemon=True)
    th.start()
    _Handler.calls = []
    yield f"http://127.0.0.1:{srv.server_address[1]}/v1"
    srv.shutdown()
    srv.server_close()


def test_llm_paraphraser_uses_endpoint_then_cache(llm_server: str, tmp_path: Path) -> None:
    p = LlmParaphraser(llm_server, "test-model", tmp_path / "cache")
    body = "Locate the cuboid corners of the can of corn."
    text, used = p.rewrite(body, ["the can of corn"])
    assert used and text == _Handler.reply
    assert _Handler.calls[0]["model"] == "test-model" and body in _Handler.calls[0]["messages"][0]["content"]
    again, used2 = LlmParaphraser(llm_server, "test-model", tmp_path / "cache").rewrite(body, ["the can of corn"])
    assert (again, used2) == (text, True) and len(_Handler.calls) == 1  # served from the on-disk cache
    # A rewrite that loses the object's name is refused: the grammar's body stays.
    assert p.rewrite("Find the box of raisins.", ["the box of raisins"]) == ("Find the box of raisins.", False)


def test_llm_paraphraser_falls_back_when_unreachable(tmp_path: Path) -> None:
    p = LlmParaphraser("http://127.0.0.1:9/v1", "m", tmp_path / "c", timeout_s=0.5)
    assert p.rewrite("Find the duck.", ["the duck"]) == ("Find the duck.", False)
