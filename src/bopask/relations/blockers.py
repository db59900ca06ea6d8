"""Rearrangement: a target needs clearing when every grasp of it collides with a neighbour; its blockers
are the neighbours those grasps collide with (the union over all candidates)."""

from __future__ import annotations

from bopask.grasp.api import colliding_objects_batch, grasp_candidates
from bopask.grasp.cache import GraspCache
from bopask.grasp.gripper import FRANKA_HAND, Gripper
from bopask.scene import Layout


def blockers_of(layout: Layout, obj_index: int, gripper: Gripper = FRANKA_HAND, cache: GraspCache | None = None
                ) -> list[int] | None:
    """Sorted object indices blocking every grasp candidate of layout.objects[obj_index].

    None when the object has no candidate at all (nothing to clear for) or some candidate is free of
    neighbours (it can be grasped as it stands). `cache`: as for `bopask.grasp.api.object_grasps`.
    """
    candidates = grasp_candidates(layout, obj_index, gripper, cache=cache)
    if not candidates:
        return None
    hits = colliding_objects_batch(layout, obj_index, candidates, gripper, cache=cache)  # one batched test of all candidates
    if not all(hits):
        return None
    return sorted({int(j) for h in hits for j in h})
