"""Grasp success over a BOP dataset: the planner's top-1 and top-5 grasps against a random antipodal one."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from bopask.errors import FrameSkipped, InputError
from bopask.grasp.api import grasp_candidates, object_grasps
from bopask.grasp.gripper import FRANKA_HAND, Gripper
from bopask.io.bop import BopDataset
from bopask.scene import Layout
from bopask.sim.build import build_scene
from bopask.sim.config import SimConfig
from bopask.sim.trial import grasp_trial
from bopask.world.layouts import LayoutConfig
from bopask.world.resolve import FrameRef, LayoutResolver


@dataclass(frozen=True)
class ObjectOutcome:
    """Trials on one object: top-1, any of the top 5, and one random antipodal candidate (None: no grasp).
    `reachable`: the arm could reach the top-1 grasp (always True for the floating hand; None: no
    grasp); `baseline_reachable` likewise for the baseline's candidate."""

    layout: str
    obj_id: int
    gt_idx: int
    n_grasps: int
    top1: bool
    top5: bool
    baseline: bool | None
    reachable: bool | None = None
    baseline_reachable: bool | None = None

    def to_json(self) -> dict:
        return asdict(self)


def dataset_layouts(root: Path, split: str, seed: int = 0) -> Iterator[Layout]:
    """One Layout per scene of the split, scene order: the layout of its first frame that resolves
    (`bopask.world.resolve`: the dataset's world pose, else the table plane from the group's depth, else
    from the posed models)."""
    ds = BopDataset(root)
    if split not in ds.splits():
        raise InputError(f"no split {split!r}; have {ds.splits()}", root)
    resolver = LayoutResolver(ds, LayoutConfig(use_given_world=True, seed=seed))
    for sid in ds.scene_ids(split):
        for group in resolver.groups(split, sid):
            try:
                yield resolver.layout(FrameRef(split, sid, group[0]), group)
                break
            except FrameSkipped:
                continue


def layout_outcomes(layout: Layout, cfg: SimConfig, gripper: Gripper = FRANKA_HAND, seed: int = 0,
                    top_k: int = 5) -> list[ObjectOutcome]:
    """Grasp trials on every object of the layout; the baseline's candidate is drawn with `seed`;
    the hand floating or on a Panda arm as cfg.arm says (see `bopask.sim.build.build_scene`)."""
    scene = build_scene(layout, gripper, cfg)
    rng = np.random.default_rng(seed)
    out = []
    for i, obj in enumerate(layout.objects):
        grasps = object_grasps(layout, i, gripper)[:top_k]
        trials = []
        for g in grasps:
            trials.append(grasp_trial(scene, i, g))
            if trials[-1].success:  # top-5 success needs one success; the rest would not change either figure
                break
        candidates = grasp_candidates(layout, i, gripper)
        base = grasp_trial(scene, i, candidates[rng.integers(len(candidates))]) if candidates else None
        out.append(ObjectOutcome(layout.key, obj.obj_id, obj.gt_idx, len(grasps),
                                 bool(trials and trials[0].success), any(t.success for t in trials),
                                 None if base is None else base.success,
                                 trials[0].reachable if trials else None, None if base is None else base.reachable))
    return out


def summarize(outcomes: list[ObjectOutcome]) -> dict:
    """SPEC's `simulate grasps` figures: rates over all objects (an object without a grasp fails); then
    how many objects' top-1 grasp (and baseline candidate) the arm could not reach, and the top-1 and
    top-5 rates over the objects whose top-1 grasp it reached (equal to the SPEC rates without an arm,
    but for objects without a grasp)."""
    n = len(outcomes)
    rate = lambda xs: float(np.mean(xs)) if len(xs) else 0.0  # noqa: E731
    reached = [o for o in outcomes if o.reachable]
    graspable = [o for o in outcomes if o.baseline is not None]
    return {"objects": n,
            "top1_success_rate": rate([o.top1 for o in outcomes]),
            "top5_success_rate": rate([o.top5 for o in outcomes]),
            "baseline_success_rate": rate([bool(o.baseline) for o in outcomes]),
            "objects_without_grasp": sum(o.n_grasps == 0 for o in outcomes),
            "objects_without_candidate": sum(o.baseline is None for o in outcomes),
            "unreachable": sum(o.reachable is False for o in outcomes),
            "baseline_unreachable": sum(o.baseline_reachable is False for o in outcomes),
            "reachable_objects": len(reached),
            "top1_success_rate_reachable": rate([o.top1 for o in reached]),
            "top5_success_rate_reachable": rate([o.top5 for o in reached]),
            # Objects with at least one antipodal candidate: the ones a parallel-jaw gripper can hold at all.
            "graspable_objects": len(graspable),
            "top1_success_rate_graspable": rate([o.top1 for o in graspable]),
            "top5_success_rate_graspable": rate([o.top5 for o in graspable]),
            "baseline_success_rate_graspable": rate([bool(o.baseline) for o in graspable])}
