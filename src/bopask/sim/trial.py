"""One grasp trial: approach along the grasp's z, close with a constant force, lift, shake, check."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bopask.geometry import invert_T, transform_points
from bopask.grasp.types import Grasp
from bopask.sim import hand
from bopask.sim.motion import shake_positions
from bopask.sim.scene import SimScene, Unreachable, body_pose


@dataclass(frozen=True)
class GraspTrial:
    """Outcome of one grasp trial. `success`: both fingers still touch the object after the shake,
    and the object rose at least half the lift height. `reachable` False: an arm could not follow the
    motion (IK failed) and the trial stopped there."""

    success: bool
    lifted_m: float  # rise of the object's origin from rest to the end [m]
    finger_contacts: int  # fingers (0–2) touching the object at the end
    opening_m: float  # finger opening at the end [m] (≈ 0: closed on air)
    reachable: bool = True


def settle(scene: SimScene) -> None:
    """Reset and let the objects come to rest with the hand parked."""
    hand.reset(scene)
    hand.step(scene, scene.cfg.settle_s)


def rested_grasp(scene: SimScene, obj_index: int, grasp: Grasp) -> Grasp:
    """`grasp`, given on Layout.objects[obj_index] as laid out, moved with the object to where it came to
    rest in the settled scene: annotated poses err by about a centimetre (an object sinks into the table or
    floats above it), so settling moves it by as much, and a grasp is executed on the object where it lies."""
    T_rest_from_laid = body_pose(scene, scene.object_body_ids[obj_index]) @ invert_T(
        scene.layout.objects[obj_index].T_world_from_model)
    return Grasp(T_rest_from_laid @ grasp.T_world_from_grasp, grasp.width_m, grasp.score,
                 transform_points(T_rest_from_laid, np.asarray(grasp.contacts_world, float)))


def grasp_and_lift(scene: SimScene, grasp: Grasp) -> None:
    """Pre-grasp stand-off, approach, close, lift by cfg.lift_m (the scene must be settled)."""
    cfg, T = scene.cfg, grasp.T_world_from_grasp
    approach = T[:3, 2]
    T_pre = T.copy()
    T_pre[:3, 3] = T[:3, 3] - approach * cfg.approach_m
    hand.open_fingers(scene, (grasp.width_m + cfg.open_margin_m) / 2, teleport=True)  # an arm reaches in with them so
    hand.set_hand_pose(scene, T_pre)
    hand.step(scene, cfg.timestep_s)
    hand.move_to(scene, T[:3, 3], cfg.approach_s)
    hand.close_fingers(scene)
    hand.step(scene, cfg.close_s)
    hand.move_to(scene, T[:3, 3] + [0.0, 0.0, cfg.lift_m], cfg.lift_s)


def held(scene: SimScene, obj_index: int) -> int:
    """How many fingers (0–2) touch Layout.objects[obj_index] now."""
    geoms = hand.touching(scene, scene.object_body_ids[obj_index])
    return sum(g in geoms for g in scene.finger_geom_ids)


def finger_opening_m(scene: SimScene) -> float:
    return float(sum(scene.data.qpos[a] for a in scene.finger_qpos_adr))


def grasp_trial(scene: SimScene, obj_index: int, grasp: Grasp) -> GraspTrial:
    """Run one grasp on Layout.objects[obj_index] as laid out, from a fresh, settled scene, moved with the
    object to where it rests (`rested_grasp`; see GraspTrial)."""
    cfg = scene.cfg
    settle(scene)
    body = scene.object_body_ids[obj_index]
    z0 = float(scene.data.xpos[body][2])
    try:
        grasp_and_lift(scene, rested_grasp(scene, obj_index, grasp))
        hand.follow(scene, shake_positions(hand.hand_position(scene), cfg.shake_amplitude_m, cfg.shake_hz,
                                           cfg.shake_cycles, cfg.timestep_s))
    except Unreachable:
        lifted = float(scene.data.xpos[body][2]) - z0
        return GraspTrial(False, lifted, held(scene, obj_index), finger_opening_m(scene), reachable=False)
    hand.step(scene, cfg.hold_s)
    lifted = float(scene.data.xpos[body][2]) - z0
    n = held(scene, obj_index)
    return GraspTrial(bool(n == 2 and lifted >= cfg.lift_m / 2), lifted, n, finger_opening_m(scene))
