"""Physical and timing parameters of the simulated trials (SI units throughout)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

from bopask.errors import InputError

# What carries the hand: "none" a floating hand; "mink" / "komo" a Panda arm whose joint paths that IK finds.
ArmKind = Literal["none", "mink", "komo"]
ARM_KINDS: tuple[ArmKind, ...] = get_args(ArmKind)


@dataclass(frozen=True)
class SimConfig:
    """Parameters of the MuJoCo scene and of the grasp / pick-and-place motions.

    Object mass = density × mesh volume, clipped to [min_mass_kg, max_mass_kg]: grocery packaging is
    mostly air, and a 5 N grip with friction 1 holds at most 2·μ·F / g ≈ 1 kg at rest. `arm` chooses,
    once, how the hand is driven when the scene is built (`bopask.sim.build.build_scene`).
    """

    timestep_s: float = 0.002
    grip_force_n: float = 5.0  # per finger, constant while closed
    friction: float = 1.0  # sliding friction of fingers, objects and table
    torsional_friction_m: float = 0.01  # condim 4: resists spin about the contact normal
    density_kg_m3: float = 200.0
    min_mass_kg: float = 0.02
    max_mass_kg: float = 0.5
    settle_s: float = 0.3  # objects come to rest before the hand moves
    approach_m: float = 0.10  # pre-grasp stand-off along the grasp's −z
    approach_s: float = 0.4
    open_margin_m: float = 0.02  # fingers open to width + margin (capped at the stroke)
    close_s: float = 0.4
    lift_m: float = 0.10
    lift_s: float = 0.5
    shake_amplitude_m: float = 0.015
    shake_hz: float = 2.0
    shake_cycles: int = 2  # per world axis x, y, z
    hold_s: float = 0.2
    carry_speed_m_s: float = 0.25  # pick-and-place transport along the path
    release_clearance_m: float = 0.01  # object bottom above the expected support before the slow descent
    place_speed_m_s: float = 0.05  # slow descent until the carried object rests on its support
    place_tolerance_m: float = 0.05  # pick-and-place success: xy distance to a goal point, or footprint gap to a goal object
    knocked_tilt_deg: float = 30.0  # another object tilted more than this is knocked over
    knocked_shift_m: float = 0.05  # ... or moved more than this
    convex_ratio: float = 0.85  # mesh volume / hull volume above this: one hull suffices
    piece_size_m: float = 0.025  # cell size of the voxel decomposition of concave meshes
    arm: ArmKind = "none"

    def __post_init__(self) -> None:
        if self.arm not in ARM_KINDS:
            raise InputError(f"--arm must be {', '.join(ARM_KINDS[:-1])} or {ARM_KINDS[-1]}, got {self.arm!r}")
