"""Execute a model's grasp and trajectory answers (SPEC predictions JSONL) on the scenes they were asked about."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bopask.errors import InputError
from bopask.grasp.gripper import FRANKA_HAND
from bopask.io.bop import BopDataset
from bopask.scene import layout_from_frame
from bopask.sim.config import SimConfig

EXECUTED_TYPES = ("grasp", "trajectory")
PATH_HEIGHT_M = 0.20  # trajectory points are lifted to this height above the table


@dataclass(frozen=True)
class AnswerOutcome:
    id: str
    type: str
    valid: bool  # parsed and lifted to 3D
    success: bool


def read_jsonl(path: Path) -> list[dict]:
    try:
        lines = path.read_text().splitlines()
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    out = []
    for n, line in enumerate(lines, 1):
        if line.strip():
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError as e:
                raise InputError(f"line {n}: not JSON ({e.msg})", path) from None
    return out


def _bop_root(out: Path, bop_root: Path | None) -> Path:
    if bop_root is not None:
        return bop_root
    manifest = out / "manifest.json"
    try:
        return Path(json.loads(manifest.read_text())["source"]["root"])
    except (FileNotFoundError, KeyError, TypeError, json.JSONDecodeError):
        raise InputError("no source.root: pass --bop-root", manifest) from None


def execute_answers(out: Path, answers: dict[str, str], bop_root: Path | None = None,
                    cfg: SimConfig | None = None) -> list[AnswerOutcome]:
    """Run answers {record id: raw model text} for the grasp and trajectory records of dataset OUT."""
    from bopask.grasp.api import object_grasps
    from bopask.score.dialects import detect_dialect
    from bopask.score.parse import parse_grasp, parse_points
    from bopask.sim.evaluate import world_of_frame
    from bopask.sim.lift import lift_grasp, lift_path
    from bopask.sim.place import pick_and_place
    from bopask.sim.scene import build_scene
    from bopask.sim.trial import grasp_trial

    cfg = cfg or SimConfig()
    records = [r for t in EXECUTED_TYPES if (out / "qa" / f"{t}.jsonl").is_file()
               for r in read_jsonl(out / "qa" / f"{t}.jsonl") if r["id"] in answers]
    ds = BopDataset(_bop_root(out, bop_root))
    by_frame: dict[tuple, list[dict]] = {}
    for r in records:
        by_frame.setdefault((r["split"], r["scene_id"], r["im_id"]), []).append(r)
    outcomes = []
    for (split, sid, im), recs in sorted(by_frame.items()):
        frame = ds.scene(split, sid).frame(im)
        T_wc = world_of_frame(frame)
        layout = layout_from_frame(frame, ds.models, T_wc)
        scene = build_scene(layout, FRANKA_HAND, cfg)
        depth, K = frame.depth_m(), frame.camera.K
        for r in recs:
            size = tuple(r["image_size"])
            dialect = detect_dialect(r["question"], size)
            text = answers[r["id"]]
            if r["type"] == "grasp":
                pts = parse_grasp(text, size, dialect)
                g = None if pts is None or depth is None else lift_grasp(pts, depth, K, T_wc, FRANKA_HAND)
                i = layout.object_index(r["target"]["obj_id"], r["target"]["gt_idx"])
                ok = g is not None and grasp_trial(scene, i, g).success
            else:
                path = lift_path(parse_points(text, size, dialect), K, T_wc, PATH_HEIGHT_M)
                src = r["target"]["from"]
                i = layout.object_index(src["obj_id"], src["gt_idx"])
                grasps = object_grasps(layout, i) if path is not None else []
                goal = np.asarray(r["target"]["path_world"], float)[-1, :2]
                g = grasps[0] if grasps else None
                ok = g is not None and pick_and_place(scene, i, g, path, goal).success
            outcomes.append(AnswerOutcome(r["id"], r["type"], g is not None, bool(ok)))
    return outcomes


def summarize_answers(outcomes: list[AnswerOutcome]) -> dict:
    """Robot success rates (0–1): overall and per executed type, with counts and answers that could not be run."""
    res: dict = {"records": len(outcomes),
                 "robot_success_rate": float(np.mean([o.success for o in outcomes])) if outcomes else 0.0}
    for t in EXECUTED_TYPES:
        os_ = [o for o in outcomes if o.type == t]
        res[t] = {"n": len(os_), "invalid": sum(not o.valid for o in os_),
                  "success_rate": float(np.mean([o.success for o in os_])) if os_ else 0.0}
    return res
