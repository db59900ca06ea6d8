"""The duplicate-id check of `iter_records`: exact (a repeat raises naming file and line, colliding hashes of
distinct ids do not) while holding ~8 bytes per id, not every id string."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bopask.answers.records import _SeenIds, iter_records
from bopask.errors import InputError


def _record(rid: str) -> dict:
    return {"id": rid, "type": "spatial", "image_size": [64, 48], "question": "q", "answer": "Yes",
            "target": {"a": {"obj_id": 1, "gt_idx": 0}, "b": {"obj_id": 2, "gt_idx": 1}, "relation": "left_of",
                       "label": True}}


def _stream(ids: list[str]) -> list[tuple[Path, int, dict]]:
    return [(Path("qa/spatial-00000.jsonl"), k, _record(rid)) for k, rid in enumerate(ids, 1)]


def _feed(ids: list[str], **kw) -> None:
    lines = _stream(ids)
    seen = _SeenIds(lambda: iter(lines), **kw)
    for path, k, rec in lines:
        seen.add(rec["id"], path, k)
    seen.check()


def test_distinct_ids_pass_also_when_their_hashes_collide():
    ids = [f"ds/test/{i:06d}/spatial/0" for i in range(500)]
    _feed(ids, batch=7, hash_bits=4)  # 16 hash values for 500 ids: every batch collides with earlier ones
    _feed(ids)


@pytest.mark.parametrize("batch", [7, 16_384])
def test_a_repeat_raises_at_its_line_within_and_across_batches(batch):
    ids = [f"ds/test/{i:06d}/spatial/0" for i in range(300)]
    ids.insert(250, ids[3])  # line 251 repeats line 4
    with pytest.raises(InputError) as e:
        _feed(ids, batch=batch, hash_bits=4)
    assert e.value.message == f"line 251: record id {ids[3]!r} appears twice"
    assert e.value.path == str(Path("qa/spatial-00000.jsonl"))


def test_iter_records_names_the_shard_and_line_of_a_repeat(tmp_path):
    qa = tmp_path / "qa"
    qa.mkdir()
    ids = [f"ds/test/{i:06d}/spatial/0" for i in range(10)]
    (qa / "spatial-00000.jsonl").write_text("".join(json.dumps(_record(i)) + "\n" for i in ids[:6]))
    (qa / "spatial-00001.jsonl").write_text("".join(json.dumps(_record(i)) + "\n" for i in ids[6:] + ids[1:2]))
    assert [r["id"] for r in iter_records(tmp_path, ("pose",))] == []
    with pytest.raises(InputError) as e:
        list(iter_records(tmp_path))
    assert e.value.message == f"line 5: record id {ids[1]!r} appears twice"
    assert e.value.path == str(qa / "spatial-00001.jsonl")
