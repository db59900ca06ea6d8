"""Question builders, one per type: from a view's facts to items (structured target + who is named).

Every builder returns at most `cfg.max_<type>` items, chosen with the given generator, in a stable
order; it appends to `notes` why a candidate was dropped.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from itertools import product

import numpy as np

from bopask.geometry import project
from bopask.grasp.gripper import FRANKA_HAND, keypoints_2d
from bopask.grasp.lift import lifts_back
from bopask.perception.cloud import VOXEL_M
from bopask.qa.cache import LayoutCache
from bopask.qa.config import GenerateConfig
from bopask.qa.facts import ViewFacts
from bopask.qa.masks import interior_point, mask_rle
from bopask.relations.depth import depth_matrix
from bopask.relations.spatial import spatial_matrix

# A capture object's surface is its cloud of VOXEL_M voxels: points lifted onto it land no closer than that.
CLOUD_LIFT_TOL_M = VOXEL_M


@dataclass
class Item:
    """One question before wording: its target (SPEC shape) and which objects its slots name."""

    qtype: str
    target: dict
    refs: dict[str, int]  # slot ("obj", "src", "dst", "a", "b") → position k in the view's facts
    rel: str | None = None
    extra: dict = field(default_factory=dict)


def _inst(f: ViewFacts, k: int) -> dict:
    return {"obj_id": int(f.obj_id[k]), "gt_idx": int(f.gt_idx[k])}


def _execution(f: ViewFacts) -> dict:
    """What executing a record needs beyond SPEC's keys: the key of the layout it was asked in (its scene,
    `manifest.layouts`) and the view's T_world_from_cam (4, 4) [m] in that layout's world frame."""
    return {"layout": f.layout.key, "T_world_from_cam": np.asarray(f.view.T_world_from_cam).tolist()}


def _choose(items: list[Item], n: int, rng: np.random.Generator) -> list[Item]:
    if len(items) <= n:
        return items
    keep = np.sort(rng.choice(len(items), size=n, replace=False))
    return [items[i] for i in keep]


def _in_random_order(f: ViewFacts, rng: np.random.Generator) -> list[int]:
    """Askable positions in a random order: costly builders stop once they have enough."""
    ks = np.flatnonzero(f.askable)
    return [int(ks[i]) for i in rng.permutation(len(ks))]


def pose_items(f: ViewFacts, cfg: GenerateConfig, rng: np.random.Generator, cache: LayoutCache,
               notes: list[str]) -> list[Item]:
    """Pose items: each askable object's 8 box corners, corners_2d (8, 2) [px] and corners_cam (8, 3) [m],
    when all lie inside the image."""
    out = []
    for k in np.flatnonzero(f.askable):
        c_cam = f.corners_cam(int(k), cfg.pose_canonical_symmetry)
        uv = project(c_cam, f.view.K)
        if not f.inside(uv):
            notes.append("pose: box corners outside the image")
            continue
        out.append(Item("pose", _inst(f, k) | {"corners_2d": uv.tolist(), "corners_cam": c_cam.tolist()},
                        {"obj": int(k)}))
    return _choose(out, cfg.max_pose, rng)


def grasp_items(f: ViewFacts, cfg: GenerateConfig, rng: np.random.Generator, cache: LayoutCache,
                notes: list[str]) -> list[Item]:
    """Grasp items: per object the first of its top grasps whose 5 keypoints points_2d [px] are in the image
    and, rounded to whole pixels, lift back to it (`bopask.grasp.lift.lifts_back`: an answer that does not
    pin its grasp down cannot be executed as meant; within 5 mm on a mesh, within the voxel size on a capture's
    cloud), with T_cam_from_grasp (4, 4) [m] and the opening
    width_m [m]."""
    out: list[Item] = []
    T_cam_from_world = f.view.T_cam_from_world
    for k in _in_random_order(f, rng):
        if len(out) >= cfg.max_grasp:
            break
        grasps = cache.grasps(f.index[k])
        if not grasps:
            notes.append("grasp: no collision-free grasp")
            continue
        seen = False
        for g in grasps[: cfg.grasp_top_k]:
            T_cam_from_grasp = T_cam_from_world @ g.T_world_from_grasp
            pts = keypoints_2d(T_cam_from_grasp, g.width_m, f.view.K, FRANKA_HAND)
            if not (f.inside(np.array(list(pts.values()))) and T_cam_from_grasp[2, 3] > 0):
                continue
            seen = True
            obj = f.layout.objects[f.index[k]]
            tol = {} if obj.model is not None else {"tol_m": CLOUD_LIFT_TOL_M}
            if lifts_back(g, obj, f.view.K, f.view.T_world_from_cam, FRANKA_HAND, **tol):
                out.append(Item("grasp", _inst(f, k) | {"points_2d": pts, "T_cam_from_grasp": T_cam_from_grasp.tolist(),
                                                        "width_m": float(g.width_m)} | _execution(f),
                                {"obj": int(k)}))
                break
        else:
            notes.append("grasp: no top grasp whose points lift back to it" if seen else
                         "grasp: no top grasp inside the image")
    return sorted(out, key=lambda it: it.refs["obj"])


def trajectory_items(f: ViewFacts, cfg: GenerateConfig, rng: np.random.Generator, cache: LayoutCache,
                     notes: list[str]) -> list[Item]:
    """Trajectory items: collision-free paths between pairs of objects, path_world (N, 3) [m] and
    path_2d (N, 2) [px], when the whole path projects into the image."""
    ks = np.flatnonzero(f.askable)
    pairs = [(int(a), int(b)) for a in ks for b in ks if a != b and f.ident[a] != f.ident[b]]
    if f.view.frame is None:
        # A capture is one view: every object's grasps are affordable, so only pairs whose object can be
        # picked are drawn (real captures often have few graspable objects among many).
        movable = [(a, b) for a, b in pairs if cache.grasps(f.index[a])]
        if pairs and not movable:  # no pair at all (one object) is "no object or pair qualifies"
            notes.append("trajectory: no collision-free grasp of the object to move")
        pairs = movable
    out: list[Item] = []
    for p in rng.permutation(len(pairs))[: 3 * cfg.max_trajectory]:
        if len(out) >= cfg.max_trajectory:
            break
        a, b = pairs[int(p)]
        if not cache.grasps(f.index[a]):  # a path the robot cannot pick the object up for does not execute
            notes.append("trajectory: no collision-free grasp of the object to move")
            continue
        path = cache.path(f.index[a], f.index[b])
        if path is None:
            notes.append("trajectory: no collision-free path")
            continue
        uv = f.view.project_world(path)
        if not f.inside(uv):
            notes.append("trajectory: path leaves the image")
            continue
        out.append(Item("trajectory", {"from": _inst(f, a), "to": _inst(f, b), "path_2d": uv.tolist(),
                                       "path_world": np.asarray(path).tolist()} | _execution(f)
                        | {"heights_m": np.asarray(path)[:, 2].tolist()}, {"src": a, "dst": b}))
    return sorted(out, key=lambda it: (it.refs["src"], it.refs["dst"]))


def rearrangement_items(f: ViewFacts, cfg: GenerateConfig, rng: np.random.Generator, cache: LayoutCache,
                        notes: list[str]) -> list[Item]:
    """Rearrangement items: objects every grasp of which is blocked, with each blocker's visible mask (COCO
    RLE) and a point_2d [px] inside it."""
    out: list[Item] = []
    for k in _in_random_order(f, rng):
        if len(out) >= cfg.max_rearrangement:
            break
        blockers = cache.blockers(f.index[k])
        if blockers is None:
            continue
        rows = []
        for b in blockers:
            kb = f.k_of(b)
            mask = None if kb is None else f.visible_mask(kb, cache.models)
            if mask is None or not mask.any():
                notes.append("rearrangement: a blocker is not visible")
                break
            rows.append(_inst(f, kb) | {"point_2d": interior_point(mask), "mask_rle": mask_rle(mask)})
        else:
            out.append(Item("rearrangement", _inst(f, k) | {"blockers": rows}, {"obj": int(k)}))
    return sorted(out, key=lambda it: it.refs["obj"])


def _even_per_axis(order: list[int], axis_of: list, n_max: int) -> list[int]:
    """Of the facts in `order` (indices into axis_of), the first few of each axis, as many in all as the first
    n_max of `order`, with counts per axis that are even where the facts allow (an even count lets each
    of an axis's relations be asked as often with a yes as with a no) and otherwise as drawn; an axis
    drawn at all keeps at least one fact (a rare above/below question is worth a ±1)."""
    axes = list(dict.fromkeys(axis_of))
    drawn = Counter(axis_of[j] for j in order[:n_max])
    have = Counter(axis_of)
    n = sum(drawn.values())

    def score(c: tuple[int, ...]) -> tuple[int, int]:
        return sum(x % 2 for x in c), sum(abs(x - drawn[ax]) for x, ax in zip(c, axes, strict=True))
    counts = [c for c in product(*(range(min(have[ax], n) + 1) for ax in axes))
              if sum(c) == n and all(x >= min(1, drawn[ax]) for x, ax in zip(c, axes, strict=True))]
    want = dict(zip(axes, min(counts, key=score), strict=True))
    taken: Counter = Counter()
    out = []
    for j in order:
        if taken[axis_of[j]] < want[axis_of[j]]:
            taken[axis_of[j]] += 1
            out.append(j)
    return out


def _pair_items(qtype: str, matrices: dict[str, np.ndarray], axes: list[tuple[str, str]], f: ViewFacts,
                n_max: int, rng: np.random.Generator) -> list[Item]:
    """Balanced yes/no items: up to n_max clear (pair, axis) facts, drawn with `rng` and evened per axis
    (`_even_per_axis`), each asked once as whichever of its relations and labels keeps that relation's yes
    and no counts in the view closest (within one of each other), then the view's overall yes and no
    counts; remaining ties are drawn with `rng`.

    Balancing per relation, not only overall, keeps a model from learning e.g. "behind → no".
    """
    ks = np.flatnonzero(f.askable)
    def labels(p: int, q: int, ax: tuple[str, str]) -> set[int]:
        return {int(matrices[r][a, b]) for r in ax for a, b in ((p, q), (q, p))}

    # A fact is asked only when it can be phrased both as a yes and as a no (two objects side by side
    # on the table are "not above" each other either way: no yes to balance it).
    facts = [(int(p), int(q), ax) for i, p in enumerate(ks) for q in ks[i + 1:] for ax in axes
             if f.ident[p] != f.ident[q] and {0, 1} <= labels(p, q, ax)]
    gap = {r: 0 for ax in axes for r in ax}  # yes − no asked so far in this view, per relation
    out = []
    for j in _even_per_axis([int(j) for j in rng.permutation(len(facts))], [fa[2] for fa in facts], n_max):
        p, q, ax = facts[j]
        options = [(a, b, r, bool(matrices[r][a, b] == 1)) for r in ax for a, b in ((p, q), (q, p))
                   if matrices[r][a, b] >= 0]
        overall = sum(gap.values())
        steps = [1 if o[3] else -1 for o in options]
        costs = [(abs(gap[o[2]] + d), abs(overall + d)) for o, d in zip(options, steps, strict=True)]
        tied = [o for o, c in zip(options, costs, strict=True) if c == min(costs)]
        a, b, r, want = tied[int(rng.integers(len(tied)))]
        gap[r] += 1 if want else -1
        out.append(Item(qtype, {"a": _inst(f, a), "b": _inst(f, b), "relation": r, "label": want},
                        {"a": a, "b": b}, rel=r))
    return out


def spatial_items(f: ViewFacts, cfg: GenerateConfig, rng: np.random.Generator, cache: LayoutCache,
                  notes: list[str]) -> list[Item]:
    """Spatial yes/no items (left/right, in front/behind, above/below), balanced as `_pair_items` says."""
    M = spatial_matrix(f.lo_world, f.hi_world, f.view.T_world_from_cam, f.view.K, cfg.relations)
    return _pair_items("spatial", M, [("left_of", "right_of"), ("in_front_of", "behind"), ("above", "below")],
                       f, cfg.max_spatial, rng)


def depth_items(f: ViewFacts, cfg: GenerateConfig, rng: np.random.Generator, cache: LayoutCache,
                notes: list[str]) -> list[Item]:
    """Depth yes/no items (farther/closer from the camera), balanced as `_pair_items` says."""
    M = depth_matrix((f.lo_world + f.hi_world) / 2, f.view.T_world_from_cam, cfg.relations)
    return _pair_items("depth", M, [("farther", "closer")], f, cfg.max_depth, rng)


BUILDERS = {"pose": pose_items, "grasp": grasp_items, "trajectory": trajectory_items,
            "rearrangement": rearrangement_items, "spatial": spatial_items, "depth": depth_items}
