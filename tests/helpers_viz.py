"""A hand-built OUT tree (SPEC "Dataset written by generate") for the overlay and report tests.

Points are placed here by hand, so the pixel checks have a truth that does not come from the code
under test. `build_out_tree` is imported by the test_viz*/test_report* modules; `select_gallery` gives the
records `viz.report.gallery_ids` picks.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from PIL import Image

from bopask.viz.report import gallery_ids

W, H = 200, 150
SCENES = (1, 2)
FRAMES = (0, 1)
BACKGROUND = (60, 60, 60)


def _inst(gt_idx: int) -> dict:
    return {"obj_id": gt_idx + 1, "gt_idx": gt_idx}


def _rect_rle(u0: int, v0: int, u1: int, v1: int) -> dict:
    """COCO RLE of the rectangle [u0, u1) × [v0, v1), as pycocotools encodes it."""
    from pycocotools import mask as mask_utils

    m = np.zeros((H, W), np.uint8, order="F")
    m[v0:v1, u0:u1] = 1
    rle = mask_utils.encode(np.asfortranarray(m))
    return {"size": [H, W], "counts": rle["counts"].decode()}


def _pts(pts: list) -> str:
    return "".join(f"<points x={u:.0f} y={v:.0f}>point{i}</points>" for i, (u, v) in enumerate(pts, 1))


def frame_records(scene_id: int, im_id: int) -> list[dict]:
    """Six records (one per type) of one frame; positions shift with the frame so frames differ."""
    o = 4 * scene_id + 2 * im_id
    base = {"dataset": "toy", "split": "test", "scene_id": scene_id, "im_id": im_id,
            "image": f"images/toy/test/{scene_id:06d}/{im_id:06d}.png", "image_size": [W, H]}
    key = f"toy/test/{scene_id:06d}/{im_id:06d}"
    bottom = [[40 + o, 120], [100 + o, 120], [112 + o, 100], [52 + o, 100]]
    corners = bottom + [[u, v - 50] for u, v in bottom]
    corners_cam = [[x, y, z] for x in (-0.05, 0.05) for y in (-0.05, 0.05) for z in (0.5, 0.6)]
    grasp = {"center": [150, 30 + o], "left_base": [135, 30 + o], "right_base": [165, 30 + o],
             "left_tip": [135, 70 + o], "right_tip": [165, 70 + o]}
    path = [[20 + o, 20], [90, 14 + o], [180, 60]]
    blockers = [{**_inst(1), "point_2d": [30, 135], "mask_rle": _rect_rle(20, 125, 41, 146)},
                {**_inst(2), "point_2d": [180, 130], "mask_rle": _rect_rle(170, 120, 191, 141)}]
    yes = (scene_id + im_id) % 2 == 0
    recs = [
        {"type": "pose", "target": {**_inst(0), "corners_2d": corners, "corners_cam": corners_cam},
         "question": "Locate the cuboid corners of the red box, output its bbox coordinates in JSON.",
         "answer": json.dumps({"bbox": corners})},
        {"type": "grasp", "target": {**_inst(0), "points_2d": grasp, "width_m": 0.03,
                                     "T_cam_from_grasp": [[1, 0, 0, 0.0], [0, 1, 0, 0.0], [0, 0, 1, 0.5], [0, 0, 0, 1]]},
         "question": "What are the five 2D points that outline the grasp plane for the red box?",
         "answer": "".join(f"<points x={u} y={v}>{n}</points>" for n, (u, v) in zip(
             ("Grasp center", "Left finger base", "Right finger base", "Left finger tip", "Right finger tip"),
             grasp.values(), strict=True))},
        {"type": "trajectory", "target": {"from": _inst(0), "to": _inst(1), "path_2d": path,
                                          "path_world": [[0.0, 0.0, 0.1], [0.1, 0.0, 0.2], [0.2, 0.05, 0.1]]},
         "question": "What is the 2D pixel path to move the red box to the location of the blue can?",
         "answer": _pts(path)},
        {"type": "rearrangement", "target": {**_inst(0), "blockers": blockers},
         "question": "Which objects should be moved first to create space for grabbing the red box?",
         "answer": json.dumps({"object markers": [b["point_2d"] for b in blockers]})},
        {"type": "spatial", "target": {"a": _inst(0), "b": _inst(1), "relation": "left_of", "label": yes},
         "question": "Is the red box to the left of the blue can?", "answer": "Yes" if yes else "No"},
        {"type": "depth", "target": {"a": _inst(1), "b": _inst(2), "relation": "farther", "label": not yes},
         "question": "Is the blue can farther from the camera than the green jar?",
         "answer": "No" if yes else "Yes"},
    ]
    return [{"id": f"{key}/{r['type']}/0", **base, **r} for r in recs]


# Per frame (scene_id, im_id): how the fake model's answer differs from the truth.
PREDICTION_SHIFT_PX = {(1, 0): 0.0, (1, 1): 30.0, (2, 1): 3.0}  # (2, 0): an unparsable answer


def _answer_text(kind: str, pts: np.ndarray) -> str:
    if kind == "pose":
        return "```json\n" + json.dumps({"bbox": np.round(pts).astype(int).tolist()}) + "\n```"
    if kind == "grasp":
        names = ("Grasp center", "Left finger base", "Right finger base", "Left finger tip", "Right finger tip")
        return "".join(f"<points x={u:.0f} y={v:.0f}>{n}</points>" for n, (u, v) in zip(names, pts, strict=True))
    if kind == "trajectory":
        return _pts(pts)
    return json.dumps({"object markers": np.round(pts).astype(int).tolist()})


def model_prediction(record: dict) -> tuple[str, np.ndarray | bool | None]:
    """A fake model's reply to a tree record, and what it means: points (N, 2) [px], a label, or None (unparsable).

    Points are the truth shifted right by PREDICTION_SHIFT_PX of the frame; yes/no answers are right
    except in frame (1, 1); frame (2, 0) answers with prose only.
    """
    frame = (record["scene_id"], record["im_id"])
    if frame not in PREDICTION_SHIFT_PX:
        return "I cannot tell from this image.", None
    t, kind = record["target"], record["type"]
    if kind in ("spatial", "depth"):
        label = t["label"] != (frame == (1, 1))
        return f"Answer: {'Yes' if label else 'No'}.", label
    pts = {"pose": lambda: t["corners_2d"], "grasp": lambda: [t["points_2d"][k] for k in
                                                              ("center", "left_base", "right_base", "left_tip", "right_tip")],
           "trajectory": lambda: t["path_2d"], "rearrangement": lambda: [b["point_2d"] for b in t["blockers"]]}[kind]()
    shifted = np.asarray(pts, float) + [PREDICTION_SHIFT_PX[frame], 0.0]
    return _answer_text(kind, shifted), shifted


def write_predictions(records: list[dict], path: Path) -> dict[str, tuple[str, object]]:
    """predictions JSONL {"id", "prediction"} of `model_prediction` for every record; returns them by id."""
    preds = {r["id"]: model_prediction(r) for r in records}
    path.write_text("".join(json.dumps({"id": i, "prediction": text}) + "\n" for i, (text, _) in preds.items()))
    return preds


def build_out_tree(root: Path) -> list[dict]:
    """Write OUT (images, qa/<type>.jsonl, manifest.json) under root; returns all its records."""
    records = []
    for sid in SCENES:
        for im_id in FRAMES:
            recs = frame_records(sid, im_id)
            img = root / recs[0]["image"]
            img.parent.mkdir(parents=True, exist_ok=True)
            Image.fromarray(np.full((H, W, 3), BACKGROUND, np.uint8)).save(img)
            records += recs
    (root / "qa").mkdir(parents=True, exist_ok=True)
    counts = {}
    for kind in ("pose", "grasp", "trajectory", "rearrangement", "spatial", "depth"):
        rows = [r for r in records if r["type"] == kind]
        counts[kind] = len(rows)
        (root / "qa" / f"{kind}.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    manifest = {"tool_version": "0.1.0", "config": {"split": "test"}, "source": "hand-built test tree",
                "counts": counts, "skipped": []}
    (root / "manifest.json").write_text(json.dumps(manifest))
    return records


def select_gallery(records: Sequence[Mapping], per_type: int, seed: int) -> list[Mapping]:
    """The records `gallery_ids` draws from `records`, in its order."""
    by_id = {r["id"]: r for r in records}
    ids: dict[str, list[str]] = {}
    for r in records:
        ids.setdefault(r["type"], []).append(r["id"])
    return [by_id[i] for i in gallery_ids(ids, per_type, seed)]
