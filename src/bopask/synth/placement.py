"""Objects on the table: stable resting poses, random yaw, non-overlapping footprints.

World frame: z up, the table top is z = 0, origin at the table's centre, x along its long edge.
Each object stands on its base (boxes sometimes lie on their largest face), its lowest point on z = 0.
Footprints are discs (the object's farthest vertex from its vertical axis plus a margin), placed by
rejection sampling in a region that grows towards the table's edges when the table gets crowded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bopask.errors import InputError
from bopask.geometry import make_T
from bopask.synth.meshes import SynthModel

TABLE_SIZE_M = (1.2, 0.8, 0.04)  # x, y, thickness; top at z = 0
FOOTPRINT_MARGIN_M = 0.01  # clearance between two footprints
EDGE_MARGIN_M = 0.05  # clearance from the table's edge
LIE_DOWN_PROB = 0.3  # chance that a box lies on its largest face
DUPLICATE_PROB = 0.35  # chance that a scene holds one object twice


@dataclass(frozen=True)
class Placement:
    """One object instance on the table."""

    obj_id: int
    T_world_from_model: np.ndarray  # (4, 4) [m]
    radius_m: float  # footprint disc radius incl. margin


def _rot_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def resting_rotation(model: SynthModel, lie_down: bool) -> np.ndarray:
    """Rotation (3, 3) world_from_model of a stable pose before yaw: upright, or a box on its largest face."""
    if not lie_down or model.revolved:
        return np.eye(3)
    # Put the model's thinnest axis vertically: rotate 90° about the other horizontal axis.
    thin = int(np.argmin(model.item.size_mm))
    if thin == 2:
        return np.eye(3)
    if thin == 1:
        return np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    return np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


def choose_objects(rng: np.random.Generator, n_catalogue: int, n_objects: int) -> list[int]:
    """obj_ids (1-based) of a scene: distinct when the catalogue allows, sometimes one of them twice."""
    ids = rng.choice(n_catalogue, size=n_objects, replace=n_objects > n_catalogue) + 1
    if n_objects >= 2 and rng.random() < DUPLICATE_PROB:
        i, j = rng.choice(n_objects, size=2, replace=False)
        ids[j] = ids[i]
    return [int(i) for i in ids]


def place_objects(rng: np.random.Generator, models: dict[int, SynthModel], obj_ids: list[int],
                  max_tries: int = 2000) -> list[Placement]:
    """Poses of `obj_ids` resting on the table without overlapping footprints."""
    half = np.array(TABLE_SIZE_M[:2]) / 2 - EDGE_MARGIN_M
    placed: list[Placement] = []
    centers: list[np.ndarray] = []
    for oid in obj_ids:
        m = models[oid]
        R = _rot_z(rng.uniform(0, 2 * np.pi)) @ resting_rotation(m, rng.random() < LIE_DOWN_PROB)
        v = m.vertices_m @ R.T
        r = float(np.linalg.norm(v[:, :2], axis=1).max()) + FOOTPRINT_MARGIN_M / 2
        for k in range(max_tries):
            # Start near the centre (a compact cluster the cameras frame well), widen when crowded.
            grow = min(1.0, 0.45 + k / (0.5 * max_tries))
            lim = np.maximum(half * grow - r, 0.0)
            xy = rng.uniform(-lim, lim)
            if all(np.linalg.norm(xy - c[:2]) >= r + p.radius_m for c, p in zip(centers, placed, strict=True)):
                break
        else:
            raise InputError(f"cannot fit {len(obj_ids)} objects on a {TABLE_SIZE_M[0]}x{TABLE_SIZE_M[1]} m table; "
                             "use fewer --objects")
        t = np.array([xy[0], xy[1], -v[:, 2].min()])
        placed.append(Placement(oid, make_T(R, t), r))
        centers.append(t)
    return placed
