"""Rearrangement: a target needs clearing when every grasp of it collides with a neighbour; its blockers
are the neighbours those grasps collide with."""

from __future__ import annotations

from bopask.grasp.gripper import FRANKA_HAND, Gripper
from bopask.scene import Layout


def blockers_of(layout: Layout, obj_index: int, gripper: Gripper = FRANKA_HAND) -> list[int] | None:
    """Sorted object indices blocking every grasp candidate of layout.objects[obj_index].

    None when the object has no candidate at all (nothing to clear for) or some candidate is free of
    neighbours (it can be grasped as it stands).
    """
    from bopask.grasp.api import colliding_objects, grasp_candidates

    candidates = grasp_candidates(layout, obj_index, gripper)
    if not candidates:
        return None
    blockers: set[int] = set()
    for g in candidates:  # best first: a free grasp usually comes early, and ends the search
        hit = colliding_objects(layout, obj_index, g, gripper)
        if not hit:
            return None
        blockers.update(int(j) for j in hit)
    return sorted(blockers)
