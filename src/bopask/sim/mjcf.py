"""MJCF text of a simulated scene's parts: table, fixtures, objects (convex pieces, mass, friction),
the hand's palm and fingers, their actuators, and the document around them.

The hand's frame is SPEC's grasp frame (origin midway between the fingertips, z = approach, x = closing
axis). Each finger slides along ±x under a position actuator whose force is clipped to
cfg.grip_force_n, so that a closed finger presses with that constant force.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from bopask.grasp.gripper import Gripper
from bopask.scene import Layout
from bopask.sim.config import SimConfig
from bopask.sim.pieces import collision_pieces, mesh_volume_m3

_FINGER_KP = 5000.0  # [N/m]: saturates at the force limit 1 mm before the target
_FINGER_MASS_KG = 0.02
HAND_MASS_KG = 0.73  # Franka Hand without fingers
FINGER_EXCLUDE = '<contact><exclude body1="finger_left" body2="finger_right"/></contact>'


@dataclass(frozen=True)
class Fixture:
    """A static box of the scene (a shelf board, a basket wall, a marked area) in the world frame [m].
    `solid` False: drawn only (a goal area), nothing collides with it."""

    name: str
    center_world: np.ndarray  # (3,)
    half_size_m: np.ndarray  # (3,), axis-aligned
    solid: bool = True
    rgba: str = "0.7 0.7 0.7 1"

    @property
    def top_m(self) -> float:
        return float(self.center_world[2] + self.half_size_m[2])

    def contains_xy(self, xy: np.ndarray) -> bool:
        return bool(np.all(np.abs(np.asarray(xy, float) - self.center_world[:2]) <= self.half_size_m[:2]))


def quat_wxyz(R: np.ndarray) -> np.ndarray:
    """MuJoCo's quaternion (4,) w x y z of a rotation matrix R (3, 3)."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return q


def fmt(a: np.ndarray) -> str:
    return " ".join(f"{x:.6g}" for x in np.ravel(a))


def hand_contents_xml(g: Gripper, cfg: SimConfig) -> str:
    """The hand's palm geom and its two finger bodies, in the grasp frame (MJCF text): the floating
    hand's free body and the arm's flange body both hold them."""
    half_t, half_w, half_l = g.finger_thickness_m / 2, g.finger_width_m / 2, g.finger_length_m / 2
    palm_half = (g.palm_width_m / 2, g.palm_thickness_m / 2, g.palm_depth_m / 2)
    stroke = g.max_width_m / 2
    fr = f"{cfg.friction} {cfg.torsional_friction_m} 0.0001"
    fingers = []
    for side, sign in (("left", -1), ("right", 1)):
        fingers.append(
            f'<body name="finger_{side}" gravcomp="1">'
            f'<joint name="finger_{side}" type="slide" axis="{sign} 0 0" range="0 {stroke}" damping="20"/>'
            f'<geom name="finger_{side}" type="box" size="{half_t} {half_w} {half_l}" '
            f'pos="{sign * half_t} 0 {-half_l}" mass="{_FINGER_MASS_KG}" condim="4" friction="{fr}" '
            f'rgba="0.9 0.9 0.9 1"/></body>')
    return (f'<geom name="palm" type="box" size="{fmt(palm_half)}" mass="{HAND_MASS_KG}" '
            f'pos="0 0 {-g.finger_length_m - palm_half[2]}" rgba="0.95 0.95 0.95 1"/>' + "".join(fingers))


def finger_actuators_xml(cfg: SimConfig) -> str:
    f = cfg.grip_force_n
    return "".join(f'<position name="finger_{s}" joint="finger_{s}" kp="{_FINGER_KP}" forcerange="{-f} {f}"/>'
                   for s in ("left", "right"))


def object_mass_kg(layout: Layout, index: int, cfg: SimConfig) -> float:
    """Mass [kg] of Layout.objects[index]: density × volume, clipped (see SimConfig)."""
    model = layout.objects[index].model
    assert model is not None, "simulating an object needs its mesh"
    return float(np.clip(cfg.density_kg_m3 * mesh_volume_m3(model.mesh), cfg.min_mass_kg, cfg.max_mass_kg))


def _fixture_xml(f: Fixture, friction: str) -> str:
    contact = f'condim="4" friction="{friction}"' if f.solid else 'contype="0" conaffinity="0"'
    return (f'<geom name="{f.name}" type="box" size="{fmt(f.half_size_m)}" pos="{fmt(f.center_world)}" '
            f'{contact} rgba="{f.rgba}"/>')


@dataclass(frozen=True)
class WorldXml:
    """The static part and the objects of a scene as MJCF fragments, and the box they span."""

    assets: str  # the objects' convex pieces
    bodies: str  # light, table, fixtures and object bodies (children of <worldbody>)
    masses_kg: list[float]  # per Layout.objects index
    lo_world: np.ndarray  # (3,) [m] corner of the objects' and fixtures' box (zeros when there are none)
    hi_world: np.ndarray  # (3,)


def world_xml(layout: Layout, cfg: SimConfig, fixtures: tuple[Fixture, ...] = ()) -> WorldXml:
    """Table (0.5 m beyond the objects and fixtures on every side, top at z = 0), fixtures and objects."""
    fr = f"{cfg.friction} {cfg.torsional_friction_m} 0.0001"
    assets, bodies, masses = [], [], []
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for i, obj in enumerate(layout.objects):
        if obj.model is None:
            raise ValueError(f"object {obj.key} of {layout.key} has no mesh; the simulator needs one")
        pieces = collision_pieces(obj.model.mesh, cfg, seed=i)
        mass = object_mass_kg(layout, i, cfg)
        masses.append(mass)
        total_vol = sum(v for _, v in pieces)
        geoms = []
        for k, (verts, vol) in enumerate(pieces):
            assets.append(f'<mesh name="o{i}_p{k}" vertex="{fmt(verts)}"/>')
            geoms.append(f'<geom name="o{i}_p{k}" type="mesh" mesh="o{i}_p{k}" mass="{mass * vol / total_vol:.6g}" '
                         f'condim="4" friction="{fr}" rgba="0.4 0.6 0.8 1"/>')
        T = obj.T_world_from_model
        bodies.append(f'<body name="obj{i}" pos="{fmt(T[:3, 3])}" quat="{fmt(quat_wxyz(T[:3, :3]))}">'
                      f'<freejoint/>{"".join(geoms)}</body>')
        v = obj.vertices_world()
        lo, hi = np.minimum(lo, v.min(0)), np.maximum(hi, v.max(0))
    for f in fixtures:
        lo, hi = np.minimum(lo, f.center_world - f.half_size_m), np.maximum(hi, f.center_world + f.half_size_m)
    some = bool(len(layout.objects) or fixtures)
    lo, hi = (lo, hi) if some else (np.zeros(3), np.zeros(3))
    center = (lo + hi) / 2
    half = np.maximum((hi - lo)[:2] / 2 + 0.5, 0.5) if some else np.array([1.0, 1.0])
    table = (f'<geom name="table" type="box" size="{half[0]:.4g} {half[1]:.4g} 0.02" '
             f'pos="{center[0]:.4g} {center[1]:.4g} -0.02" condim="4" friction="{fr}" rgba="0.6 0.45 0.3 1"/>')
    static = f'<light pos="0 0 3" dir="0 0 -1"/>{table}{"".join(_fixture_xml(f, fr) for f in fixtures)}'
    return WorldXml("".join(assets), static + "".join(bodies), masses, lo, hi)


def mjcf(name: str, cfg: SimConfig, assets: str, worldbody: str, actuators: str, extra: str = "") -> str:
    """A whole MJCF document with the simulator's options; `extra`: <contact>/<equality> sections."""
    return (f'<mujoco model="{name}"><compiler angle="radian" autolimits="true"/>'
            f'<option timestep="{cfg.timestep_s}" cone="elliptic" impratio="10" integrator="implicitfast"/>'
            f'<asset>{assets}</asset><worldbody>{worldbody}</worldbody>{extra}'
            f'<actuator>{actuators}</actuator></mujoco>')
