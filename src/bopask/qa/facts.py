"""What one view of a layout shows: each object's pose for that frame, world box, visibility and name.

Poses come from the frame's own GT when the view has a BOP frame (objects may move between frames),
else from the layout. Visibility is BOP's visib_fract (scene_gt_info, or rendered masks when the
dataset has none); capture objects are segmented, so visible by construction.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bopask.geometry import box_corners, transform_points
from bopask.io.models import ModelSet
from bopask.qa.boxes import upright_box
from bopask.qa.symmetry import canonical_corners
from bopask.relations.instances import instance_qualifiers
from bopask.relations.spatial import RelationConfig
from bopask.scene import Layout, View

# Objects this little visible still count as twins when instances are told apart.
_PRESENT_VISIB = 0.05


@dataclass
class ViewFacts:
    """Per object of a view (arrays of length N, in `index` order)."""

    layout: Layout
    view: View
    index: list[int]  # object indices in layout.objects
    obj_id: np.ndarray  # (N,)
    gt_idx: np.ndarray  # (N,)
    T_world_from_model: np.ndarray  # (N, 4, 4) [m]
    lo_world: np.ndarray  # (N, 3) [m] world AABB
    hi_world: np.ndarray  # (N, 3)
    visib: np.ndarray  # (N,) visible fraction 0–1
    askable: np.ndarray  # (N,) bool: visible enough and centre inside the image
    qualifiers: list[list[str] | None]  # per object: [] unique, [...] ways to single it out, None ambiguous
    ident: np.ndarray  # (N,) int: equal for objects a question would name alike (same obj_id, or same label)
    _masks: np.ndarray | None = field(default=None, repr=False)

    @property
    def size(self) -> tuple[int, int]:
        """(W, H) [px] of the view's image."""
        return (int(self.view.width), int(self.view.height))

    def k_of(self, obj_index: int) -> int | None:
        """Position in these arrays of layout object `obj_index`, None when the view does not show it."""
        return self.index.index(obj_index) if obj_index in self.index else None

    def inside(self, uv_px: np.ndarray) -> bool:
        """True when every point (M, 2) [px] is finite and inside [0, W] × [0, H]."""
        uv = np.asarray(uv_px, float).reshape(-1, 2)
        W, H = self.size
        return bool(np.all(np.isfinite(uv)) and np.all((uv >= 0) & (uv <= [W, H])))

    def corners_cam(self, k: int, canonical_symmetry: bool = False) -> np.ndarray:
        """The 8 SPEC-ordered corners (8, 3) [m] of object k's model box (capture: its upright box) in the camera.

        Under the frame's GT pose, as SPEC defines them; with `canonical_symmetry`, a symmetric model's box
        is taken under its canonical symmetry-equivalent pose instead (`qa.symmetry`).
        """
        o = self.layout.objects[self.index[k]]
        T_cam_from_world = self.view.T_cam_from_world
        if o.model is not None:
            T_cam_from_model = T_cam_from_world @ self.T_world_from_model[k]
            if self.view.frame is not None:  # exactly the stored GT pose, not its round trip through the world
                T_cam_from_model = self.view.frame.instances[int(self.gt_idx[k])].T_cam_from_model
            if canonical_symmetry:
                return canonical_corners(T_cam_from_model, o.model.info)
            return transform_points(T_cam_from_model, box_corners(o.model.info.bbox_min_m, o.model.info.bbox_size_m))
        T_world_from_box, bmin, bsize = upright_box(o.vertices_world())
        return transform_points(T_cam_from_world @ T_world_from_box, box_corners(bmin, bsize))

    def visible_mask(self, k: int, models: ModelSet | None) -> np.ndarray:
        """Visible mask (H, W) bool of object k: BOP mask_visib file, rendered, or the capture's segment."""
        if self._masks is None:
            self._masks = _visible_masks(self, models)
        return self._masks[k]


def _visible_masks(f: ViewFacts, models: ModelSet | None) -> np.ndarray:
    fr = f.view.frame
    if fr is None:
        inst = None if f.layout.capture is None else f.layout.capture.instance_mask
        if inst is None:
            raise ValueError(f"layout {f.layout.key}: capture view without an instance mask")
        return np.stack([np.asarray(inst) == oid for oid in f.obj_id])
    files = [fr.mask(int(g), visible=True) for g in f.gt_idx]
    if all(m is not None for m in files):
        return np.stack(files)
    from bopask.perception.masks import frame_masks

    _, vis = frame_masks(fr, models)
    return vis[f.gt_idx]


def _identities(objs: list) -> np.ndarray:
    keys = [f"label:{o.label.strip().lower()}" if o.label else f"id:{o.obj_id}" for o in objs]
    return np.unique(np.array(keys, dtype=object), return_inverse=True)[1].astype(int) if keys else np.zeros(0, int)


def view_facts(layout: Layout, view: View, models: ModelSet | None, cfg: RelationConfig) -> ViewFacts:
    """Facts of every layout object the view shows (its `gt_idx_of`)."""
    index = sorted(view.gt_idx_of, key=lambda i: view.gt_idx_of[i])
    objs = [layout.objects[i] for i in index]
    gt = np.array([view.gt_idx_of[i] for i in index], dtype=int)
    fr = view.frame
    Ts, lo, hi = [], [], []
    for o, g in zip(objs, gt, strict=True):
        T = o.T_world_from_model
        if fr is not None and o.model is not None:
            T = view.T_world_from_cam @ fr.instances[int(g)].T_cam_from_model
        v = transform_points(T, o.model.vertices_m) if o.model is not None else o.vertices_world()
        Ts.append(T)
        lo.append(v.min(0))
        hi.append(v.max(0))
    n = len(objs)
    facts = ViewFacts(layout, view, index, np.array([o.obj_id for o in objs], dtype=int), gt,
                      np.array(Ts).reshape(n, 4, 4), np.array(lo).reshape(n, 3), np.array(hi).reshape(n, 3),
                      np.ones(n), np.zeros(n, bool), [], _identities(objs))
    if fr is not None and n:
        infos = [fr.instances[int(g)].gt_info for g in gt]
        if all(i is not None for i in infos):
            facts.visib = np.array([i.visib_fract for i in infos], float)
        else:
            vis = np.array([facts.visible_mask(k, models).sum() for k in range(n)], float)
            from bopask.perception.masks import rendered_depths

            full = (rendered_depths(fr, models)[gt] > 0).reshape(n, -1).sum(1)
            facts.visib = np.where(full > 0, vis / np.maximum(full, 1), 0.0)
    centers = (facts.lo_world + facts.hi_world) / 2
    uv = view.project_world(centers) if n else np.zeros((0, 2))
    inside = np.array([facts.inside(p) for p in uv], bool)
    present = facts.visib >= _PRESENT_VISIB
    quals: list[list[str] | None] = [None] * n
    if present.any():
        pk = np.flatnonzero(present)
        for k, q in zip(pk, instance_qualifiers(facts.ident[pk], centers[pk], view.T_world_from_cam, cfg), strict=True):
            quals[k] = q
    facts.qualifiers = quals
    facts.askable = (facts.visib >= cfg.min_visib_fract) & inside & np.array([q is not None for q in quals], bool)
    return facts
