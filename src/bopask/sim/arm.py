"""The Franka Panda arm carrying the simulator's hand: its MuJoCo scene and its IK model.

The arm is the Panda URDF's (`bopask.sim.panda`). The URDF's Franka Hand is replaced at the flange by
the simulator's own hand (`mjcf.hand_contents_xml`), mounted as the real one (fingers 58.4 mm below the
flange, closing along the flange frame rotated −45° about z), so that a grasp closes exactly as with the
floating hand. Each joint has a joint-impedance servo, kp (target angle − angle) + kv (target speed −
speed), as a position and a velocity actuator whose sum is limited to the URDF effort, and every link is
gravity compensated. The robot's geoms collide with the world and the objects but not with one another.

The base stands on the table (z = 0) beside the long side of the objects' bounding box, facing it,
ARM_CENTER_M from the box centre (further when the near side would come closer than ARM_STANDOFF_M).
"""

from __future__ import annotations

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from bopask.errors import InputError
from bopask.geometry import make_T
from bopask.grasp.gripper import Gripper
from bopask.scene import Layout
from bopask.sim.arm_drive import ArmDriver
from bopask.sim.config import ArmKind, SimConfig
from bopask.sim.ik import ArmIk
from bopask.sim.komo import KomoIk, komo_available
from bopask.sim.mjcf import (
    FINGER_EXCLUDE,
    HAND_MASS_KG,
    Fixture,
    finger_actuators_xml,
    hand_contents_xml,
    mjcf,
    world_xml,
)
from bopask.sim.panda import ARM_PACKAGE, Q_HOME, PandaModel, panda_urdf, read_panda
from bopask.sim.scene import SimScene, compile_scene

ARM_CENTER_M = 0.5  # base axis to the centre of the objects' box: top-down grasps are easiest 0.3–0.7 m out
ARM_STANDOFF_M = 0.2  # ... and at least this to its near side
_KP_NM_RAD = 4000.0  # stiff enough to track within a millirad under a 0.5 kg load
_KV_NMS_RAD = 80.0  # about critical for the links' URDF inertias
_DAMPING_NMS_RAD = 1.0  # passive (joint friction)
_ARMATURE = 0.05
_HAND_YAW_RAD = np.pi / 4  # grasp x (closing axis) = the Franka hand's y, the hand at −45° about the flange z


def _f(a: np.ndarray) -> str:
    return " ".join(f"{x:.9g}" for x in np.ravel(a))


def T_flange_from_grasp(gripper: Gripper) -> np.ndarray:
    """(4, 4) [m]: the grasp frame (TCP between the fingertips) in the flange frame."""
    R = Rotation.from_euler("z", _HAND_YAW_RAD).as_matrix()
    return make_T(R, [0.0, 0.0, gripper.palm_depth_m + gripper.finger_length_m])


def arm_xml(panda: PandaModel, T_world_from_base: np.ndarray, hand: str, gripper: Gripper) -> tuple[str, str]:
    """(assets, worldbody fragment) of the arm on its base with `hand` (MJCF, grasp frame) at the
    flange and a site "grasp" at the TCP."""
    assets = [f'<mesh name="panda_link0" file="{panda.link0_mesh}"/>']
    q_base = Rotation.from_matrix(T_world_from_base[:3, :3]).as_quat()
    head = (f'<body name="panda_link0" childclass="robot" pos="{_f(T_world_from_base[:3, 3])}" '
            f'quat="{_f(np.roll(q_base, 1))}"><geom type="mesh" mesh="panda_link0"/>')
    tail = "</body>"
    for k, lk in enumerate(panda.links, 1):
        assets.append(f'<mesh name="panda_link{k}" file="{lk.mesh}"/>')
        head += (f'<body name="panda_link{k}" pos="{_f(lk.pos_parent)}" quat="{_f(lk.quat_parent)}" gravcomp="1">'
                 f'<inertial pos="{_f(lk.com_m)}" mass="{lk.mass_kg:.6g}" diaginertia="{_f(lk.inertia)}"/>'
                 f'<joint name="{lk.joint}" axis="0 0 1" range="{lk.range_rad[0]:.6g} {lk.range_rad[1]:.6g}" '
                 f'damping="{_DAMPING_NMS_RAD}" armature="{_ARMATURE}" '
                 f'actuatorfrcrange="{-lk.effort_nm} {lk.effort_nm}"/>'
                 f'<geom type="mesh" mesh="panda_link{k}" rgba="0.95 0.95 0.95 1"/>')
        tail += "</body>"
    T = T_flange_from_grasp(gripper)
    T[2, 3] += panda.flange_m
    q_hand = np.roll(Rotation.from_matrix(T[:3, :3]).as_quat(), 1)
    head += (f'<body name="hand" pos="{_f(T[:3, 3])}" quat="{_f(q_hand)}" gravcomp="1">'
             f'<site name="grasp" size="0.005"/>{hand}</body>')
    return "".join(assets), head + tail


def arm_actuators_xml(panda: PandaModel) -> str:
    """Per joint a position actuator (ctrl: target angle [rad]) named as the joint, then per joint a
    velocity actuator (ctrl: target speed [rad/s]) named joint + "_v"."""
    return ("".join(f'<position name="{lk.joint}" joint="{lk.joint}" kp="{_KP_NM_RAD}"/>' for lk in panda.links)
            + "".join(f'<velocity name="{lk.joint}_v" joint="{lk.joint}" kv="{_KV_NMS_RAD}"/>' for lk in panda.links))


_ROBOT_DEFAULT = '<default><default class="robot"><geom contype="2" conaffinity="1"/></default></default>'


def base_pose(lo_world: np.ndarray, hi_world: np.ndarray) -> np.ndarray:
    """T_world_from_base (4, 4): on the table beside the long side of the box [lo, hi] (3,) [m],
    facing its centre (see module doc)."""
    c, half = (lo_world + hi_world) / 2, (hi_world - lo_world) / 2
    if half[0] >= half[1]:  # long side along x: stand at −y, face +y
        d = max(ARM_CENTER_M, half[1] + ARM_STANDOFF_M)
        return make_T(Rotation.from_euler("z", np.pi / 2).as_matrix(), [c[0], c[1] - d, 0.0])
    d = max(ARM_CENTER_M, half[0] + ARM_STANDOFF_M)
    return make_T(np.eye(3), [c[0] - d, c[1], 0.0])


def require_arm(method: ArmKind) -> PandaModel:
    """The Panda model for IK method `method` ("mink"); InputError when the method is unknown or
    unavailable, or the arm model's package is not installed."""
    if method == "komo":
        if not komo_available():
            raise InputError("--arm komo is unavailable: it needs the RAI `robotic` package (pip install robotic; "
                             "Debian liblapack3); use --arm mink")
    elif method != "mink":
        raise InputError(f"--arm must be none, mink or komo, got {method!r}")
    urdf = panda_urdf()
    if urdf is None:
        raise InputError(f"--arm {method} needs the Panda model of the `{ARM_PACKAGE}` package "
                         f"(pip install {ARM_PACKAGE}, or bopask[sim])")
    return read_panda(urdf)


def ik_model_xml(panda: PandaModel, T_world_from_base: np.ndarray, gripper: Gripper, cfg: SimConfig) -> str:
    """The arm alone with the hand's palm (no fingers, no world): what the IK solves over."""
    half = (gripper.palm_width_m / 2, gripper.palm_thickness_m / 2, gripper.palm_depth_m / 2)
    palm = (f'<geom name="palm" type="box" size="{_f(half)}" mass="{HAND_MASS_KG}" '
            f'pos="0 0 {-gripper.finger_length_m - half[2]}"/>')
    assets, body = arm_xml(panda, T_world_from_base, palm, gripper)
    return mjcf("panda_ik", cfg, assets, body, "", _ROBOT_DEFAULT)


def build_arm_scene(layout: Layout, gripper: Gripper, cfg: SimConfig, fixtures: tuple[Fixture, ...]) -> SimScene:
    """The layout's scene with the hand on a Panda arm (see module doc), parked in Q_HOME, its joint
    paths found by the IK method cfg.arm. Raises InputError when that method is unavailable or the arm
    model is missing."""
    panda = require_arm(cfg.arm)
    w = world_xml(layout, cfg, fixtures)
    T_base = base_pose(w.lo_world, w.hi_world)
    assets, body = arm_xml(panda, T_base, hand_contents_xml(gripper, cfg), gripper)
    xml = mjcf(layout.key, cfg, w.assets + assets, w.bodies + body,
               finger_actuators_xml(cfg) + arm_actuators_xml(panda), _ROBOT_DEFAULT + FINGER_EXCLUDE)

    def driver_of(model: mujoco.MjModel) -> ArmDriver:
        J, A = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_ACTUATOR
        names = [lk.joint for lk in panda.links]
        arm_qadr = np.array([model.jnt_qposadr[mujoco.mj_name2id(model, J, n)] for n in names])
        arm_act = np.array([mujoco.mj_name2id(model, A, n) for n in names])
        arm_vel = np.array([mujoco.mj_name2id(model, A, n + "_v") for n in names])
        ik = ArmIk(mujoco.MjModel.from_xml_string(ik_model_xml(panda, T_base, gripper, cfg)), Q_HOME)
        if cfg.arm == "komo":
            ik = KomoIk(ik, T_base, Q_HOME)
        return ArmDriver(ik, arm_qadr, arm_act, arm_vel, Q_HOME.copy(), T_base, ik.forward(Q_HOME))

    return compile_scene(layout, xml, w.masses_kg, gripper, cfg, fixtures, driver_of)
