"""`bopask report` on the hand-built OUT tree: files, offline-ness, statistics, determinism, bad input."""

from __future__ import annotations

import base64
import json
import re
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from bopask.errors import InputError
from bopask.io.images import read_rgb
from bopask.viz.overlay import TRUTH_RGB
from bopask.viz.report import (
    GalleryDraw,
    ReportConfig,
    frame_anchors,
    gallery_ids,
    write_report,
)
from bopask.viz.stats import dataset_stats
from helpers_viz import build_out_tree, select_gallery

TYPES = ("pose", "grasp", "trajectory", "rearrangement", "spatial", "depth")


class _Refs(HTMLParser):
    """Every URL-bearing attribute of a page, and the gallery cards' data attributes."""

    def __init__(self) -> None:
        super().__init__()
        self.urls: list[tuple[str, str]] = []
        self.cards: list[dict] = []
        self.tags: list[str] = []

    def handle_starttag(self, tag: str, attrs: list) -> None:
        a = dict(attrs)
        self.tags.append(tag)
        self.urls += [(tag, a[k]) for k in ("src", "href", "action", "poster") if a.get(k)]
        if tag == "article":
            self.cards.append(a)


@pytest.fixture(scope="module")
def tree(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[dict], Path]:
    out = tmp_path_factory.mktemp("report") / "out"
    records = build_out_tree(out)
    return out, records, write_report(ReportConfig(out=out, per_type=3))


def _parse(index: Path) -> _Refs:
    p = _Refs()
    p.feed(index.read_text(encoding="utf-8"))
    return p


def test_report_is_self_contained_and_offline(tree) -> None:
    out, _, index = tree
    assert index == out / "report" / "index.html"
    p = _parse(index)
    assert "script" in p.tags and "style" in p.tags
    for tag, url in p.urls:
        assert not re.match(r"^(https?:)?//", url), (tag, url)  # no CDN, no server
        if url.startswith("data:"):
            assert url.startswith("data:image/svg+xml;base64,")
            assert base64.b64decode(url.split(",", 1)[1]).lstrip().startswith(b"<?xml")
        else:
            assert (index.parent / url).is_file(), url
    assert not any(tag in ("link", "iframe") for tag, _ in p.urls)
    assert sum(url.startswith("data:") for _, url in p.urls) == 7  # the statistics figures


def test_gallery_capped_per_type_with_thumbnails(tree) -> None:
    _, records, index = tree
    cards = _parse(index).cards
    assert [c["data-type"] for c in cards] == [t for t in TYPES for _ in range(3)]
    ids = {r["id"]: r for r in records}
    for c in cards:
        r = ids[c["data-id"]]
        assert c["data-scene"] == f"toy/test/{r['scene_id']:06d}"
        assert c["data-answer"] == ({True: "yes", False: "no"}[r["target"]["label"]] if r["type"] in ("spatial", "depth")
                                    else "points")


def test_thumbnail_shows_the_overlay_at_the_record_points(tree) -> None:
    out, records, _ = tree
    for rec in (r for r in records if r["type"] == "pose"):
        thumb = out / "report" / "img" / (rec["id"].replace("/", "_") + ".png")
        if thumb.is_file():
            img = read_rgb(thumb)  # 200 × 150 < thumb_px: stored at full size
            for u, v in rec["target"]["corners_2d"]:
                assert tuple(img[v, u]) == TRUTH_RGB
            break
    else:
        pytest.fail("no pose thumbnail written")


def test_same_inputs_same_bytes(tree, tmp_path: Path) -> None:
    out, _, index = tree
    first = {p.name: p.read_bytes() for p in (out / "report").rglob("*") if p.is_file()}
    write_report(ReportConfig(out=out, per_type=3))
    again = {p.name: p.read_bytes() for p in (out / "report").rglob("*") if p.is_file()}
    assert first == again
    other = write_report(ReportConfig(out=out, per_type=1))
    assert len(list(other.parent.glob("img/*.png"))) == 6  # stale thumbnails of the earlier run are gone


def test_gallery_selection_deterministic() -> None:
    records = [{"id": f"d/s/000001/{i:06d}/{t}/0", "type": t} for i in range(20) for t in TYPES]
    a = select_gallery(records, 4, seed=3)
    assert a == select_gallery(records, 4, seed=3)
    assert [r["type"] for r in a] == [t for t in TYPES for _ in range(4)]
    assert any(x != y for x, y in zip(a, select_gallery(records, 4, seed=4), strict=True))
    assert len(select_gallery(records[:3], 10, seed=0)) == 3


@pytest.mark.parametrize("shuffled", [False, True])
def test_streamed_gallery_draws_what_the_sorted_id_lists_give(shuffled) -> None:
    # generate's order (ids sorted within a type) and a shuffled one (read again, sorted, as gallery_ids does)
    records = [{"id": f"d/s/{s:06d}/{i:06d}/{t}/{k}", "type": t} for t in TYPES for s in range(3)
               for i in range(7) for k in range(1 + i % 3)]
    if shuffled:
        records = [records[i] for i in np.random.default_rng(5).permutation(len(records))]
    ids: dict[str, list[str]] = {}
    for r in records:
        ids.setdefault(r["type"], []).append(r["id"])
    for per_type, seed in ((4, 0), (5, 9), (100, 1)):
        draw = GalleryDraw(per_type, seed)
        assert list(draw.noting(iter(records))) == records
        assert draw.unsorted == (set(TYPES) if shuffled else set())
        assert draw.ids(lambda: iter(records)) == gallery_ids(ids, per_type, seed)


def test_statistics_against_the_hand_built_tree(tree) -> None:
    _, records, _ = tree
    s = dataset_stats(records)
    assert s.n_records == 24 and s.n_frames == 4 and len(s.per_scene) == 2
    assert s.per_type == dict.fromkeys(TYPES, 4)
    assert s.yes_no == {"spatial": {"yes": 2, "no": 2}, "depth": {"yes": 2, "no": 2}}
    # path_world (0,0,.1) → (.1,0,.2) → (.2,.05,.1): √0.02 + √0.0225
    assert list(s.path_length_m) == pytest.approx([np.sqrt(0.02) + 0.15] * 4)
    assert list(s.path_waypoints) == [3] * 4 and list(s.blockers_per_record) == [2] * 4
    assert list(s.objects_per_frame) == [3] * 4  # gt_idx 0, 1, 2 are named in every frame


def test_anchors_prefer_pose_box_centres(tree) -> None:
    _, records, _ = tree
    a = frame_anchors(records)["toy/test/000001/000000"]
    pose = next(r for r in records if r["type"] == "pose" and r["scene_id"] == 1 and r["im_id"] == 0)
    assert a[0] == pytest.approx(tuple(np.mean(pose["target"]["corners_2d"], axis=0)))
    assert a[1] == (30.0, 135.0) and a[2] == (180.0, 130.0)  # the blockers' points


def test_bad_out_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no question-answer records"):
        write_report(ReportConfig(out=tmp_path))
    build_out_tree(tmp_path)
    with open(tmp_path / "qa" / "pose.jsonl", "a") as f:
        f.write("{not json\n")
    with pytest.raises(InputError, match=r"line 5") as e:
        write_report(ReportConfig(out=tmp_path))
    assert e.value.path.endswith("pose.jsonl")


@pytest.mark.slow
def test_cli_report_json_and_bad_input(tree, tmp_path: Path) -> None:
    out, _, _ = tree
    cli = [sys.executable, "-m", "bopask.cli", "report"]
    r = subprocess.run([*cli, str(out), "--per-type", "2", "--json"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert Path(res["report"]) == out / "report" / "index.html" and res["thumbnails"] == 12
    r = subprocess.run([*cli, str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "no question-answer records" in r.stderr


# Expected verdicts of the fake model (helpers_viz.model_prediction), worked out by hand from SPEC:
# a 30 px shift on a 200 × 150 image misses trajectory ends (tolerance 5% of the 250 px diagonal) and both
# blocker masks (20 px wide), drops the box IoU below 50%, but keeps grasp nce = 30 px / 30 px base width < 2.
EXPECTED_RESULT = {(1, 0): dict.fromkeys(TYPES, "pass"), (2, 1): dict.fromkeys(TYPES, "pass"),
                   (2, 0): dict.fromkeys(TYPES, "invalid"),
                   (1, 1): {"pose": "fail", "grasp": "pass", "trajectory": "fail", "rearrangement": "fail",
                            "spatial": "fail", "depth": "fail"}}


@pytest.fixture(scope="module")
def scored_tree(tmp_path_factory: pytest.TempPathFactory):
    from helpers_viz import write_predictions

    out = tmp_path_factory.mktemp("scored") / "out"
    records = build_out_tree(out)
    preds = write_predictions(records, out.parent / "preds.jsonl")
    index = write_report(ReportConfig(out=out, predictions=out.parent / "preds.jsonl", per_type=4, worst=2))
    return out, records, preds, index


def test_verdicts_and_worst_cases_match_the_hand_worked_truth(scored_tree) -> None:
    from bopask.viz.report import score_for_report

    out, records, _, index = scored_tree
    scored = score_for_report(out, out.parent / "preds.jsonl", index.parent, worst=2)
    for r in records:
        assert scored.result(r["id"]) == EXPECTED_RESULT[(r["scene_id"], r["im_id"])][r["type"]], r["id"]
    worst = scored.worst
    assert list(worst) == list(TYPES)
    for kind, ids in worst.items():
        assert ids[0] == f"toy/test/000002/000000/{kind}/0"  # the unparsable answer is the worst
    assert worst["pose"][1] == "toy/test/000001/000001/pose/0"  # then the 30 px shift
    assert scored.metrics["types"]["spatial"]["accuracy"] == pytest.approx(50.0)  # 2 of 4 right
    assert all(scored.metrics["types"][t]["invalid"] == 1 for t in TYPES)


def test_report_shows_scores_worst_cases_and_verdicts(scored_tree) -> None:
    out, records, _, index = scored_tree
    html = index.read_text(encoding="utf-8")
    assert 'id="scores-table"' in html and 'id="worst"' in html
    for t in TYPES:
        assert f'<tr data-type="{t}"><td>{t}</td><td>4</td><td>1</td><td>0</td>' in html
    cards = _parse(index).cards
    gallery = cards[-24:]
    assert len(cards) == 24 + 2 * 6  # the gallery and 2 worst cases per type
    for c in gallery:
        r = next(x for x in records if x["id"] == c["data-id"])
        assert c["data-result"] == EXPECTED_RESULT[(r["scene_id"], r["im_id"])][r["type"]]
    assert (index.parent / "per_sample.jsonl").is_file()


def test_prediction_overlay_drawn_beside_the_truth(scored_tree) -> None:
    from bopask.viz.overlay import PRED_RGB
    from bopask.viz.report import focus_box, frame_anchors

    out, records, preds, _ = scored_tree
    rec = next(r for r in records if r["id"] == "toy/test/000001/000001/pose/0")  # 2nd worst pose: in the report
    pred_pts = preds[rec["id"]][1]
    gallery = read_rgb(out / "report" / "img" / "toy_test_000001_000001_pose_0_pred.png")  # full image
    truth = read_rgb(out / "report" / "img" / "toy_test_000001_000001_pose_0_worst_truth.png")  # zoomed
    pred = read_rgb(out / "report" / "img" / "toy_test_000001_000001_pose_0_worst_pred.png")
    x0, y0, x1, y1 = focus_box(rec, pred_pts, frame_anchors(records)["toy/test/000001/000001"], 200, 150)
    scale = truth.shape[1] / (x1 - x0)
    assert truth.shape == pred.shape and scale > 1
    assert truth.shape[0] == pytest.approx((y1 - y0) * scale, abs=1)

    def zoomed(uv):
        return tuple(int((c - o + 0.5) * scale) for c, o in zip(uv, (x0, y0), strict=True))

    for (u, v), (pu, pv) in zip(rec["target"]["corners_2d"], pred_pts, strict=True):
        assert tuple(gallery[int(round(pv)), int(round(pu))]) == PRED_RGB
        tu, tv = zoomed((u, v))
        assert tuple(truth[tv, tu]) == TRUTH_RGB
        qu, qv = zoomed((pu, pv))
        assert tuple(pred[qv, qu]) == PRED_RGB
    assert not np.any(np.all(truth == PRED_RGB, axis=2))


def test_focus_box_holds_the_points_in_the_image_aspect() -> None:
    from bopask.viz.report import focus_box
    from helpers_viz import frame_records

    recs = {r["type"]: r for r in frame_records(1, 0)}
    pose = recs["pose"]
    box = focus_box(pose, np.array([[150.0, 60.0]]), {}, 200, 150)
    x0, y0, x1, y1 = box
    pts = np.vstack([pose["target"]["corners_2d"], [[150, 60]]])
    assert (x0 <= pts[:, 0].min()) and (pts[:, 0].max() <= x1) and (y0 <= pts[:, 1].min()) and (pts[:, 1].max() <= y1)
    assert 0 <= x0 and 0 <= y0 and x1 <= 200 and y1 <= 150
    assert (x1 - x0) / (y1 - y0) == pytest.approx(200 / 150, abs=0.02)
    assert focus_box(recs["spatial"], None, {0: (10, 10)}, 200, 150) is None
    far = np.array([[0.0, 0.0], [199.0, 149.0]])
    assert focus_box(pose, far, {}, 200, 150) is None  # the whole image


def test_cli_missing_predictions_file_is_bad_input(tree, tmp_path: Path) -> None:
    out, _, _ = tree
    r = subprocess.run([sys.executable, "-m", "bopask.cli", "report", str(out), "--predictions",
                        str(tmp_path / "none.jsonl")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "none.jsonl" in r.stderr and r.stderr.count("\n") == 1


def test_record_that_does_not_fit_its_image_is_bad_input(tmp_path: Path) -> None:
    records = build_out_tree(tmp_path)
    bad = next(r for r in records if r["type"] == "rearrangement")
    bad["target"]["blockers"][0]["mask_rle"]["size"] = [10, 10]  # not the 150 × 200 image
    (tmp_path / "qa" / "rearrangement.jsonl").write_text(json.dumps(bad) + "\n")
    with pytest.raises(InputError, match=bad["id"]):
        write_report(ReportConfig(out=tmp_path))


def test_worst_rows_streamed_equal_the_full_sort() -> None:
    from bopask.viz.report import _worst_key, worst_rows

    rng = np.random.default_rng(3)
    rows = [{"id": f"r{i:04d}", "type": "pose" if i % 3 else "spatial", "valid": bool(rng.random() < 0.9),
             "iou": float(rng.integers(0, 5)), "accuracy": float(rng.integers(0, 2) * 100)} for i in range(900)]
    for n in (0, 2, 7):
        got = worst_rows(iter(rows), n)
        assert list(got) == ["pose", "spatial"]
        for kind, kept in got.items():
            assert kept == sorted((r for r in rows if r["type"] == kind), key=_worst_key)[:n]
