"""Grasp proposal backends behind one protocol, for tests (no tests here; the package grasps with
`bopask.grasp.api`): the antipodal sampler and an adapter for learned models with local weights
(Contact-GraspNet, M2T2). Nothing is ever downloaded."""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Protocol

import numpy as np

from bopask.errors import InputError
from bopask.grasp.gripper import FRANKA_HAND, Gripper
from bopask.grasp.sampler import SamplerParams, sample_grasps
from bopask.grasp.types import Grasp


class GraspBackend(Protocol):
    """Proposes grasps on one object's cloud; grasps come back in the points' frame, best first."""

    def propose(self, points: np.ndarray, normals: np.ndarray | None = None, *,
                scene_points: np.ndarray | None = None, gripper: Gripper = FRANKA_HAND) -> list[Grasp]:
        """points (N, 3) [m] of the object, normals (N, 3) unit outward (if known), scene_points (M, 3)
        [m] the surrounding cloud (learned models use it as context)."""
        ...


@dataclass(frozen=True)
class AntipodalBackend:
    """The default: `sampler.sample_grasps` (needs normals)."""

    params: SamplerParams = field(default_factory=SamplerParams)
    seed: int = 0

    def propose(self, points: np.ndarray, normals: np.ndarray | None = None, *,
                scene_points: np.ndarray | None = None, gripper: Gripper = FRANKA_HAND) -> list[Grasp]:
        if normals is None:
            raise InputError("the antipodal backend needs point normals")
        gs = sample_grasps(points, normals, gripper, self.params, np.random.default_rng(self.seed))
        order = np.argsort(-gs.score, kind="stable")
        return [Grasp(gs.T_frame_from_grasp[i], float(gs.width_m[i]), float(gs.score[i]), gs.contacts[i])
                for i in order]


def grasp_from_hand_pose(T_frame_from_hand: np.ndarray, width_m: float, score: float,
                         gripper: Gripper = FRANKA_HAND) -> Grasp:
    """A learned model's Franka-hand pose (origin at the flange, z towards the fingers, x the closing axis,
    as Contact-GraspNet and M2T2 output it) → SPEC's grasp (origin between the fingertips)."""
    T = np.array(T_frame_from_hand, float)
    tip_offset = gripper.palm_depth_m + gripper.finger_length_m
    T[:3, 3] = T[:3, 3] + tip_offset * T[:3, 2]
    x = T[:3, 0]
    contacts = np.stack([T[:3, 3] - x * width_m / 2, T[:3, 3] + x * width_m / 2])
    return Grasp(T, float(width_m), float(score), contacts)


_MODULES = {"contact_graspnet": "contact_graspnet_pytorch", "m2t2": "m2t2"}


@dataclass
class LearnedGraspBackend:
    """Adapter for a learned grasp model with local weights only.

    `predict` is the model's inference callable: (points (N, 3), scene_points (M, 3) | None) →
    (T_frame_from_hand (G, 4, 4), widths_m (G,), scores (G,)). Without one, the model's Python package is
    imported and asked for `load_predictor(weights_path)`; missing weights or package raise InputError.
    """

    kind: Literal["contact_graspnet", "m2t2"]
    weights: Path
    predict: object | None = None

    def __post_init__(self) -> None:
        self.weights = Path(self.weights)
        if not self.weights.exists():
            raise InputError(f"{self.kind} weights not found (bopask never downloads weights)", self.weights)
        if self.predict is None:
            name = _MODULES[self.kind]
            try:
                mod = importlib.import_module(name)
            except ImportError:
                raise InputError(f"{self.kind} needs its Python package {name!r} installed", self.weights) from None
            loader = getattr(mod, "load_predictor", None)
            if loader is None:
                raise InputError(f"package {name!r} has no load_predictor(weights_path)", self.weights)
            self.predict = loader(self.weights)

    def propose(self, points: np.ndarray, normals: np.ndarray | None = None, *,
                scene_points: np.ndarray | None = None, gripper: Gripper = FRANKA_HAND) -> list[Grasp]:
        T, widths, scores = self.predict(points, scene_points)  # type: ignore[operator]
        grasps = [grasp_from_hand_pose(T[i], min(float(widths[i]), gripper.max_width_m), float(scores[i]), gripper)
                  for i in range(len(scores))]
        return sorted(grasps, key=lambda g: -g.score)
