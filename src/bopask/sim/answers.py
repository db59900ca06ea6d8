"""Execute a model's grasp and trajectory answers (SPEC predictions JSONL) on the scenes they were asked about."""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from bopask.answers.dialects import detect_dialect
from bopask.answers.parse import parse_grasp, parse_points
from bopask.answers.records import iter_records
from bopask.errors import InputError
from bopask.grasp.api import object_grasps
from bopask.grasp.gripper import FRANKA_HAND
from bopask.grasp.lift import lift_grasp_on_object
from bopask.grasp.types import Grasp
from bopask.io.bop import BopDataset
from bopask.progress import Progress
from bopask.qa.config import GenerateConfig
from bopask.scene import Layout, View
from bopask.sim.build import build_scene
from bopask.sim.config import SimConfig
from bopask.sim.lift import lift_path
from bopask.sim.place import PlaceTrial, pick_and_place, plan_carry
from bopask.sim.scene import SimScene
from bopask.sim.trial import grasp_trial
from bopask.world.layouts import LayoutConfig
from bopask.world.resolve import FrameRef, LayoutResolver, view_of

EXECUTED_TYPES = ("grasp", "trajectory")
PATH_HEIGHT_M = 0.20  # a path whose objects are unknown is lifted to this height above the table


@dataclass(frozen=True)
class AnswerOutcome:
    """One executed answer. `planned`: the same record's ground truth (the planner's grasp, or its path)
    executed the same way, when asked for (None otherwise) — the reference the answer is compared with.
    `lifted`: the answer in 3D (grasp: T_world_from_grasp (4, 4) and width_m [m]; trajectory: path_world
    (N, 3) [m]), None when it could not be lifted; `reason`: why it failed ("" on success)."""

    id: str
    type: str
    valid: bool  # parsed and lifted to 3D
    success: bool
    planned: bool | None = None
    lifted: dict | None = None
    reason: str = ""

    def to_json(self) -> dict:
        return asdict(self)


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


def read_manifest(out: Path) -> dict:
    """OUT/manifest.json ({} when there is none: records then resolve on their own frames)."""
    manifest = out / "manifest.json"
    if not manifest.is_file():
        return {}
    try:
        return json.loads(manifest.read_text())
    except json.JSONDecodeError as e:
        raise InputError(f"not JSON ({e.msg})", manifest) from None


def bop_root_of(out: Path, manifest: dict, bop_root: Path | None) -> Path:
    """The BOP root a dataset was made from: `bop_root` when given, else the manifest's source.root."""
    if bop_root is not None:
        return bop_root
    try:
        return Path(manifest["source"]["root"])
    except (KeyError, TypeError):
        raise InputError("no source.root: pass --bop-root", out / "manifest.json") from None


def layout_config_of(manifest: dict) -> LayoutConfig:
    """The LayoutConfig `generate` built the dataset's layouts with (its manifest's configuration)."""
    c = manifest.get("config", {})
    d = GenerateConfig()
    return replace(d, layout_tol_m=c.get("layout_tol_m", d.layout_tol_m),
                   use_given_world=c.get("use_given_world", d.use_given_world), seed=c.get("seed", d.seed)
                   ).layout_config()


class RecordScenes:
    """The layout, view and MuJoCo scene each record was asked on, each layout built and compiled once:
    the frames `manifest.layouts` lists for the record's `target.layout` (older records without it: the
    frame's own static group), under the manifest's layout configuration."""

    def __init__(self, ds: BopDataset, manifest: dict, cfg: SimConfig, layouts: tuple[Layout, ...] = ()) -> None:
        self.resolver = LayoutResolver(ds, layout_config_of(manifest))
        self.frames = {row["layout"]: row["frames"] for row in manifest.get("layouts", [])}
        self.known = {lay.key: lay for lay in layouts}  # built already (generate's own units)
        self.cfg = cfg
        self._scenes: dict[str, SimScene] = {}

    def layout_view(self, rec: dict) -> tuple[Layout, View]:
        if (lay := self.known.get(rec["target"].get("layout"))) is not None:
            return lay, view_of(lay, int(rec["im_id"]))
        ref = FrameRef(rec["split"], int(rec["scene_id"]), int(rec["im_id"]), rec.get("sensor"))
        return self.resolver.view(ref, self.frames.get(rec["target"].get("layout")))

    def scene(self, layout: Layout) -> SimScene:
        if layout.key not in self._scenes:
            self._scenes[layout.key] = build_scene(layout, FRANKA_HAND, self.cfg)
        return self._scenes[layout.key]


def record_T_world_from_cam(rec: dict, view: View) -> np.ndarray:
    """T_world_from_cam (4, 4) [m] of the record's view: the one it carries, else its resolved view's."""
    T = rec["target"].get("T_world_from_cam")
    return view.T_world_from_cam if T is None else np.asarray(T, float)


def execute_record(rec: dict, text: str, scenes: RecordScenes, reference: bool = False) -> AnswerOutcome:
    """Lift one answer text of a grasp or trajectory record to 3D and run it on the record's scene."""
    layout, view = scenes.layout_view(rec)
    scene = scenes.scene(layout)
    size, t = tuple(rec["image_size"]), rec["target"]
    T_wc = record_T_world_from_cam(rec, view)
    dialect = detect_dialect(rec["question"], size)
    planned, lifted, reason = None, None, ""
    if rec["type"] == "grasp":
        i = _index_in_view(view, t)
        pts = parse_grasp(text, size, dialect)
        g = None if pts is None else lift_grasp_on_object(pts, view.K, T_wc, FRANKA_HAND, layout.objects[i])
        valid = g is not None
        if g is not None:
            lifted = {"T_world_from_grasp": g.T_world_from_grasp.tolist(), "width_m": g.width_m}
            trial = grasp_trial(scene, i, g)
            ok = trial.success
            reason = "" if ok else _grasp_reason(trial, scene.cfg.lift_m)
        else:
            ok, reason = False, "unparsable" if pts is None else "not liftable: no reachable grasp fits the points"
        if reference:
            g_ref = Grasp(T_wc @ np.asarray(t["T_cam_from_grasp"], float), float(t["width_m"]), 0.0, np.zeros((2, 3)))
            planned = grasp_trial(scene, i, g_ref).success
    else:
        i, j = (_index_in_view(view, t[k]) for k in ("from", "to"))
        ends_xy = np.stack([layout.objects[k].center_world()[:2] for k in (i, j)])
        pts = parse_points(text, size, dialect)
        path = lift_path(pts, view.K, T_wc, PATH_HEIGHT_M, ends_xy, _heights(t), np.asarray(t["path_2d"], float))
        path_ref = np.asarray(t["path_world"], float)
        grasps = object_grasps(layout, i)
        valid = path is not None
        ok = False
        if path is None:
            reason = "unparsable" if len(pts) < 2 else "not liftable: a ray misses its height"
        elif not grasps:
            reason = "no grasp of the object to move"
        else:
            lifted = {"path_world": path.tolist()}
            trial = carry(scene, i, grasps, path, j)
            ok = trial.success
            reason = "" if ok else _place_reason(trial)
        if reference:
            planned = bool(grasps) and carry(scene, i, grasps, path_ref, j).success
    return AnswerOutcome(rec["id"], rec["type"], valid, bool(ok), planned, lifted, reason)


def _heights(target: dict) -> np.ndarray | None:
    h = target.get("heights_m")
    return None if h is None else np.asarray(h, float)


def _index_in_view(view: View, inst: dict) -> int:
    """Layout index of the object a record names (obj_id, gt_idx of the record's own frame)."""
    for k, g in view.gt_idx_of.items():
        if g == inst["gt_idx"]:
            return k
    raise KeyError(f"view {view.im_id} shows no gt index {inst['gt_idx']}")


def _grasp_reason(trial, lift_m: float) -> str:
    if not trial.reachable:
        return "unreachable"
    if trial.finger_contacts < 2:
        return f"dropped: {trial.finger_contacts} finger(s) on the object"
    return f"slipped: lifted {trial.lifted_m * 1e3:.0f} mm of {lift_m * 1e3:.0f}"


def _place_reason(trial) -> str:
    if not trial.reachable:
        return "unreachable"
    if not trial.grasped:
        return "not grasped"
    if trial.knocked:
        return f"knocked over: objects {list(trial.knocked)}"
    if trial.tipped:
        return "tipped over once let go"
    return f"missed the goal: {trial.error_m * 1e3:.0f} mm away"


def execute_answers(out: Path, answers: dict[str, str], bop_root: Path | None = None,
                    cfg: SimConfig | None = None, reference: bool = False, progress: bool = False) -> list[AnswerOutcome]:
    """Run answers {record id: raw model text} for the grasp and trajectory records of dataset OUT on
    the scenes they were asked on (`RecordScenes`), in record order; with `reference`, also each record's
    own target (see AnswerOutcome.planned); cfg.arm: the hand floating or on a Panda arm (see
    `bopask.sim.build.build_scene`); progress: on stderr, with rate and time left."""
    manifest = read_manifest(out)
    # streamed shard by shard: only the answered records are kept
    records = [r for r in iter_records(out, EXECUTED_TYPES) if r["id"] in answers]
    scenes = RecordScenes(BopDataset(bop_root_of(out, manifest, bop_root)), manifest, cfg or SimConfig())
    outcomes = []
    with Progress(len(records), "simulate predictions", "answer", enabled=progress) as bar:
        for r in records:
            outcomes.append(execute_record(r, answers[r["id"]], scenes, reference))
            bar.update()
    return outcomes


def carry(scene: SimScene, index: int, grasps: list[Grasp], path_world: np.ndarray, goal_index: int) -> PlaceTrial:
    """A pick-and-place of object `index` along path_world (N, 3) [m], set down at its end, to be beside
    or on object `goal_index`, with the grasp, arm posture and set-down spot `bopask.sim.place.plan_carry` picks from
    `grasps` (non-empty)."""
    c = plan_carry(scene, index, grasps, path_world, goal_index=goal_index)
    return pick_and_place(scene, index, c.grasp, path_world, posture=c.posture, goal_index=goal_index, spot=c.spot)


def summarize_answers(outcomes: list[AnswerOutcome]) -> dict:
    """Robot success rates (0–1): overall and per executed type, with counts, answers that could not be
    run, and (when the reference was run) the planned targets' own rate beside each."""
    rate = lambda xs: float(np.mean(xs)) if len(xs) else 0.0  # noqa: E731
    res: dict = {"records": len(outcomes), "robot_success_rate": rate([o.success for o in outcomes])}
    ref = [o for o in outcomes if o.planned is not None]
    if ref:
        res["planned_success_rate"] = rate([o.planned for o in ref])
    for t in EXECUTED_TYPES:
        os_ = [o for o in outcomes if o.type == t]
        res[t] = {"n": len(os_), "invalid": sum(not o.valid for o in os_), "success_rate": rate([o.success for o in os_]),
                  "failures": dict(sorted(Counter(o.reason.split(":")[0] for o in os_ if not o.success).items()))}
        if ref:
            res[t]["planned_success_rate"] = rate([o.planned for o in os_ if o.planned is not None])
    return res
