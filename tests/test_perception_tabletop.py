"""Mask-free segmentation on real captures (../shared/data/real), run with mask.png hidden.

Truth: each masked capture's own mask.png (mask IoU of the best-matching segment), and the union masks of
the captures that ship only a union (gqcnn clutter): segmented objects must lie inside it.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from helpers_real import best_iou, hidden_copy

MASKED = ["sixdof_graspnet_demo", "gqcnn_primesense", "graspnet1b_kinect"]


def _real_captures(real: Path, source: str, with_file: str) -> list[Path]:
    return sorted(p.parent for p in (real / source).glob(f"*/{with_file}"))


@pytest.fixture(scope="module")
def ious(real_root: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, list[float]]:
    """IoU of every mask.png instance with its best segment, per source, segmented with mask.png hidden."""
    from bopask.io.capture import load_capture
    from bopask.world.unmasked import segment_capture

    out: dict[str, list[float]] = {}
    tmp = tmp_path_factory.mktemp("hidden")
    for source in MASKED:
        for cap_dir in _real_captures(real_root, source, "mask.png"):
            truth = load_capture(cap_dir).instance_mask
            cap = load_capture(hidden_copy(cap_dir, tmp / source / cap_dir.name))
            assert cap.instance_mask is None
            seg = segment_capture(cap).instance_mask
            out.setdefault(source, []).extend(best_iou(truth == i, seg) for i in np.unique(truth) if i != 0)
    return out


def test_segmentation_finds_the_single_objects(ious: dict[str, list[float]]) -> None:
    for source, v in ious.items():
        print(source, "IoU", np.round(v, 2).tolist())
    single = np.array(ious["sixdof_graspnet_demo"] + ious["gqcnn_primesense"])
    assert len(single) == 12
    assert np.mean(single >= 0.5) >= 0.9, ious


def test_segmentation_finds_the_masked_objects(ious: dict[str, list[float]]) -> None:
    allv = np.concatenate([v for v in ious.values()])
    assert len(allv) == 21  # 6 + 6 single objects, 9 in the GraspNet frame
    assert np.mean(allv >= 0.5) >= 0.9, ious


def test_segments_of_clutter_lie_inside_the_union(real_root: Path, tmp_path: Path) -> None:
    """gqcnn clutter: touching objects, only their union is known; every segment over the union's bounding
    box lies inside it, and the segments cover most of it."""
    from bopask.io.capture import load_capture
    from bopask.world.unmasked import segment_capture

    for cap_dir in _real_captures(real_root, "gqcnn_primesense", "objects_union_mask.png"):
        union = np.asarray(Image.open(cap_dir / "objects_union_mask.png")) > 0
        seg = segment_capture(load_capture(cap_dir)).instance_mask
        vv, uu = np.nonzero(union)
        box = np.zeros_like(union)
        box[vv.min():vv.max() + 1, uu.min():uu.max() + 1] = True
        near = [i for i in np.unique(seg[box]) if i != 0 and box[seg == i].mean() > 0.5]
        assert near, cap_dir
        for i in near:
            assert union[seg == i].mean() > 0.75, (cap_dir, i)
        assert (union & (seg > 0)).sum() > 0.8 * union.sum(), cap_dir


def test_segment_command_and_grasps_without_mask(real_root: Path, tmp_path: Path) -> None:
    """`bopask segment` writes a PNG whose ids are numbered left to right; `grasps`, `world` and `plan` run on
    a capture without mask.png on those same ids."""
    cap = hidden_copy(real_root / "ucn_demo" / "000000", tmp_path / "cap")
    run = [sys.executable, "-m", "bopask.cli"]
    r = subprocess.run([*run, "segment", str(cap), "--out", str(tmp_path / "m.png")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    m = np.asarray(Image.open(tmp_path / "m.png"))
    n = int(m.max())
    assert r.stdout.strip() == f"wrote {tmp_path / 'm.png'}: {n} objects"
    assert m.dtype == np.uint8 and n >= 6 and sorted(np.unique(m)) == list(range(n + 1))
    cols = [np.nonzero(m == i)[1].mean() for i in range(1, n + 1)]
    assert cols == sorted(cols)
    g = subprocess.run([*run, "grasps", str(cap), "--json"], capture_output=True, text=True)
    assert g.returncode == 0, g.stderr
    res = json.loads(g.stdout)
    assert res["mask_source"] == "segmented"
    assert [o["id"] for o in res["objects"]] == list(range(1, n + 1))
    w = subprocess.run([*run, "world", str(cap), "--json"], capture_output=True, text=True)
    assert w.returncode == 0, w.stderr
    assert 0.3 < json.loads(w.stdout)["camera_height_m"] < 1.5
    p = subprocess.run([*run, "plan", str(cap), "--from", "1", "--to", str(n), "--json"], capture_output=True,
                       text=True)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["found"]


def test_ask_and_report_on_a_real_capture_without_mask(real_root: Path, tmp_path: Path) -> None:
    """`ask` on a real capture with no mask.png asks the question types about the segmented objects, named by what
    the image shows (size, colour), never by number; `report` renders those records."""
    from bopask.perception.appearance import SIZE_CLASSES_M

    cap = hidden_copy(real_root / "ucn_demo" / "000000", tmp_path / "cap")
    run = [sys.executable, "-m", "bopask.cli"]
    r = subprocess.run([*run, "ask", str(cap), "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    recs = [json.loads(line) for line in r.stdout.splitlines()]
    # Rearrangement needs an object that blocks another's grasp: asked only where the clouds show one.
    assert {x["type"] for x in recs} >= {"pose", "grasp", "trajectory", "spatial", "depth"}
    sizes = tuple(n for _, n in SIZE_CLASSES_M)
    for x in recs:
        assert "object 1" not in x["question"] and "number" not in x["question"], x["question"]
        assert any(f"{s} " in x["question"] for s in sizes), x["question"]
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert manifest["layout"]["mask_source"] == "segmented"
    rep = subprocess.run([*run, "report", str(tmp_path / "out")], capture_output=True, text=True)
    assert rep.returncode == 0, rep.stderr
    cards = sorted((tmp_path / "out" / "report" / "img").glob("*.png"))
    assert len(cards) == len(recs)  # one overlay of the real image per record
    html = (tmp_path / "out" / "report" / "index.html").read_text()
    assert all(f"img/{c.name}" in html for c in cards)


def test_ask_uses_labels_of_a_real_mask(real_root: Path) -> None:
    """With mask.png and labels.json (the GraspNet frame), the questions name the objects by their labels."""
    from bopask.io.capture import load_capture
    from bopask.qa.ask import AskConfig, ask

    folder = real_root / "graspnet1b_kinect" / "example_0000"
    labels = load_capture(folder).labels
    recs = ask(AskConfig(folder))
    assert {x["type"] for x in recs} >= {"pose", "grasp", "spatial", "depth"}
    named = {lab for lab in labels.values() for x in recs if lab.lower() in x["question"].lower()}
    assert len(named) >= 5, named


def _overhead_scene(heights_m: np.ndarray, rgb: np.ndarray, blur_px: float = 0.0) -> tuple:
    """Depth (H, W) [m], K and T_world_from_cam of a camera 0.6 m straight above a table, seeing the height map
    heights_m (H, W) [m] (smoothed over blur_px pixels, as real depth is across edges) with small noise."""
    from scipy import ndimage

    H, W = heights_m.shape
    K = np.array([[500.0, 0, W / 2], [0, 500.0, H / 2], [0, 0, 1]])
    T_world_from_cam = np.eye(4)
    T_world_from_cam[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T_world_from_cam[2, 3] = 0.6
    h = ndimage.gaussian_filter(heights_m, blur_px) if blur_px else heights_m
    depth = 0.6 - h + np.random.default_rng(0).normal(0, 0.0005, (H, W))
    return rgb, depth.astype(np.float32), K, T_world_from_cam


def test_flattened_object_parts_join_their_object_and_flat_sheets_do_not() -> None:
    """An object part whose depth lies in the table (a flattened flank) but whose colour is the object's joins the
    object; a coloured sheet flat on the table alone is no object."""
    from bopask.perception.tabletop import segment_tabletop

    H, W = 240, 320
    hts = np.zeros((H, W))
    rgb = np.zeros((H, W, 3), np.uint8)
    rgb[:] = (40, 120, 60)  # a green table
    hts[100:150, 60:110] = 0.06  # a 6 cm box ...
    rgb[100:150, 60:140] = (200, 180, 30)  # ... whose yellow extends 30 px over table-height depth
    rgb[90:140, 220:280] = (200, 30, 40)  # a red sheet on the table
    seg = segment_tabletop(*_overhead_scene(hts, rgb)).instance_mask
    obj = np.zeros((H, W), bool)
    obj[100:150, 60:140] = True
    assert seg.max() == 1
    assert (obj & (seg == 1)).sum() / (obj | (seg == 1)).sum() > 0.9
    assert not seg[90:140, 220:280].any()


def test_a_low_object_between_two_taller_ones_is_its_own() -> None:
    """A low white box pressed between a red and a blue taller one (smoothed depth joins all three in one cluster):
    it does not drain into its neighbours, each of the three is found."""
    from bopask.perception.tabletop import segment_tabletop

    H, W = 240, 320
    hts = np.zeros((H, W))
    rgb = np.zeros((H, W, 3), np.uint8)
    rgb[:] = (40, 120, 60)
    boxes = [((slice(80, 160), slice(60, 120)), 0.08, (200, 30, 40)),
             ((slice(80, 160), slice(120, 200)), 0.03, (235, 235, 235)),
             ((slice(80, 160), slice(200, 260)), 0.08, (30, 60, 200))]
    for sl, hz, col in boxes:
        hts[sl] = hz
        rgb[sl] = col
    seg = segment_tabletop(*_overhead_scene(hts, rgb, blur_px=3.0)).instance_mask
    assert seg.max() == 3
    for sl, _, _ in boxes:
        truth = np.zeros((H, W), bool)
        truth[sl] = True
        assert max((truth & (seg == i)).sum() / (truth | (seg == i)).sum() for i in (1, 2, 3)) > 0.7, sl
