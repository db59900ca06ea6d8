"""The Franka Panda arm as the `pybullet` package's URDF describes it (pybullet_data/franka_panda/panda.urdf,
read without importing pybullet): kinematics, joint limits, torque limits, link masses and collision
meshes, and the arm's named postures.
"""

from __future__ import annotations

import importlib.util
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

ARM_PACKAGE = "pybullet"  # ships pybullet_data/franka_panda (the `sim` extra)
N_JOINTS = 7
Q_HOME = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])  # Franka's "ready" pose [rad]
# Franka's "ready" pose, then two crouched ones (shoulder back, elbow bent more, the wrist tipped or
# not): the forearm then comes down more steeply beside a tall neighbour. A carry is planned with the
# first that clears (`place.plan_carry`).
POSTURES = (Q_HOME, Q_HOME + np.array([0.0, -0.5, 0.0, -0.7, 0.0, 0.6, 0.0]),
            Q_HOME + np.array([0.0, -0.7, 0.0, -0.7, 0.0, 0.0, 0.0]))


def panda_urdf() -> Path | None:
    """Path of pybullet_data's Panda URDF, None when the package is not installed."""
    spec = importlib.util.find_spec("pybullet_data")
    if spec is None or not spec.submodule_search_locations:
        return None
    path = Path(next(iter(spec.submodule_search_locations))) / "franka_panda" / "panda.urdf"
    return path if path.is_file() else None


@dataclass(frozen=True)
class PandaLink:
    """One moving link and the revolute joint into it (URDF values; the joint axis is the body's z)."""

    joint: str
    pos_parent: np.ndarray  # (3,) [m] joint origin in the parent link
    quat_parent: np.ndarray  # (4,) w x y z
    range_rad: tuple[float, float]
    effort_nm: float
    mass_kg: float
    com_m: np.ndarray  # (3,) in the link
    inertia: np.ndarray  # (3,) diagonal [kg m²]
    mesh: Path


@dataclass(frozen=True)
class PandaModel:
    link0_mesh: Path
    links: tuple[PandaLink, ...]  # link1 … link7
    flange_m: float  # link7 origin to the flange along its z


def _vec(s: str | None) -> np.ndarray:
    return np.array([float(x) for x in (s or "0 0 0").split()])


def read_panda(urdf: Path) -> PandaModel:
    """The arm part (link0 … link7 and the flange) of the Panda URDF."""
    root = ET.parse(urdf).getroot()
    links = {lk.get("name"): lk for lk in root.iter("link")}
    joints = {j.get("name"): j for j in root.iter("joint")}

    def mesh_of(link: str) -> Path:
        fn = links[link].find("collision/geometry/mesh").get("filename")
        return urdf.parent / fn.removeprefix("package://")

    out = []
    for k in range(1, N_JOINTS + 1):
        j = joints[f"panda_joint{k}"]
        o, lim = j.find("origin"), j.find("limit")
        rpy = _vec(o.get("rpy"))
        q_xyzw = Rotation.from_euler("xyz", rpy).as_quat()  # URDF rpy: fixed axes x, y, z
        link = j.find("child").get("link")
        inertial = links[link].find("inertial")
        I = inertial.find("inertia")
        out.append(PandaLink(f"panda_joint{k}", _vec(o.get("xyz")), np.roll(q_xyzw, 1),
                             (float(lim.get("lower")), float(lim.get("upper"))), float(lim.get("effort")),
                             float(inertial.find("mass").get("value")), _vec(inertial.find("origin").get("xyz")),
                             np.array([float(I.get(a)) for a in ("ixx", "iyy", "izz")]), mesh_of(link)))
    flange = _vec(joints["panda_joint8"].find("origin").get("xyz"))
    return PandaModel(mesh_of("panda_link0"), tuple(out), float(flange[2]))
