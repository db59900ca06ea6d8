"""Objects on the table: stable resting poses, random yaw, non-overlapping footprints.

World frame: z up, the table top is z = 0, origin at the table's centre, x along its long edge.
Each object stands on its base (boxes sometimes lie on their largest face), its lowest point on z = 0.
Loose scenes (`place_objects`): footprints are discs (the object's farthest vertex from its vertical
axis plus a margin), placed by rejection sampling in a region that grows towards the table's edges when
the table gets crowded. Cluttered scenes (`place_cluttered`): footprints are the convex hulls of the
posed vertices on the table; the lowest object narrow enough for a parallel gripper stands in the middle and
every other one slides in towards it from its own direction around it until a sampled gap of
CLUTTER_GAP_M separates it from its nearest neighbour, so that the middle object is hemmed in.
Disjoint convex footprints of convex-hulled objects resting on z = 0 cannot interpenetrate.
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
CLUTTER_GAP_M = (0.005, 0.015)  # gap range between a cluttered object and its nearest neighbour
HEMMED_MAX_WIDTH_M = 0.07  # the middle object of a cluttered scene fits a parallel gripper's 80 mm stroke
CLUTTER_STEP_M = 0.0005  # resolution of the slide (the gap reached exceeds the sampled one by less)


@dataclass(frozen=True)
class Placement:
    """One object instance on the table."""

    obj_id: int
    T_world_from_model: np.ndarray  # (4, 4) [m]
    radius_m: float  # footprint disc radius incl. margin
    footprint_xy: np.ndarray | None = None  # (M, 2) [m] convex hull of the footprint, counter-clockwise (cluttered)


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


def footprint_hull(points_xy: np.ndarray) -> np.ndarray:
    """Convex hull (M, 2) [m] of points (N, 2), counter-clockwise."""
    from scipy.spatial import ConvexHull

    return np.asarray(points_xy)[ConvexHull(points_xy).vertices]


def polygon_gap(a_xy: np.ndarray, b_xy: np.ndarray) -> float:
    """Distance [m] between convex polygons (M, 2) and (K, 2) (counter-clockwise); 0 when they overlap."""
    def edge_normals(p: np.ndarray) -> np.ndarray:
        e = np.roll(p, -1, axis=0) - p
        return np.stack([e[:, 1], -e[:, 0]], 1)  # outward for a counter-clockwise polygon

    axes = np.vstack([edge_normals(a_xy), edge_normals(b_xy)])
    pa, pb = a_xy @ axes.T, b_xy @ axes.T
    if not np.any((pa.max(0) < pb.min(0)) | (pb.max(0) < pa.min(0))):
        return 0.0  # no separating axis: the polygons overlap

    def vertex_edge(p: np.ndarray, q: np.ndarray) -> float:
        q0, e = q, np.roll(q, -1, axis=0) - q
        d = p[:, None, :] - q0[None]
        s = np.clip(np.einsum("nmk,mk->nm", d, e) / np.maximum(np.einsum("mk,mk->m", e, e), 1e-18), 0, 1)
        return float(np.linalg.norm(d - s[..., None] * e[None], axis=2).min())

    # Disjoint convex polygons are nearest at a vertex of one and an edge of the other.
    return min(vertex_edge(a_xy, b_xy), vertex_edge(b_xy, a_xy))


def _hemmed_first(models: dict[int, SynthModel], obj_ids: list[int]) -> list[int]:
    """obj_ids with the object to hem in moved to the front: the lowest one a hand can close around
    (narrow side at most HEMMED_MAX_WIDTH_M), so that its taller neighbours are in the way of its grasps."""
    size = [models[o].item.size_mm for o in obj_ids]
    fits = [i for i, s in enumerate(size) if min(s[:2]) * 1e-3 <= HEMMED_MAX_WIDTH_M]
    k = min(fits, key=lambda i: (size[i][2], i)) if fits else 0
    return [obj_ids[k], *obj_ids[:k], *obj_ids[k + 1:]]


def place_cluttered(rng: np.random.Generator, models: dict[int, SynthModel], obj_ids: list[int],
                    max_dirs: int = 24) -> list[Placement]:
    """Poses of `obj_ids` packed tightly on the table: 5–15 mm between neighbours, one hemmed in the middle.

    Returned in `obj_ids` order. Each object keeps at least its sampled gap to every other footprint.
    """
    half = np.array(TABLE_SIZE_M[:2]) / 2 - EDGE_MARGIN_M
    order = _hemmed_first(models, obj_ids)
    theta0 = rng.uniform(0, 2 * np.pi)
    n_around = max(len(order) - 1, 1)
    placed: list[tuple[int, Placement]] = []
    for i, oid in enumerate(order):
        m = models[oid]
        R = _rot_z(rng.uniform(0, 2 * np.pi)) @ resting_rotation(m, rng.random() < LIE_DOWN_PROB)
        v = m.vertices_m @ R.T
        hull = footprint_hull(v[:, :2])
        r = float(np.linalg.norm(v[:, :2], axis=1).max())
        gap = rng.uniform(*CLUTTER_GAP_M)
        if i == 0:
            xy = rng.uniform(-0.05, 0.05, size=2)
        else:
            xy = None
            # Spread the neighbours around the middle object, then slide each in along its ray.
            base = theta0 + 2 * np.pi * (i - 1) / n_around + rng.uniform(-0.1, 0.1)
            for d in range(max_dirs):
                th = base + 2 * np.pi * d / max_dirs
                u = np.array([np.cos(th), np.sin(th)])
                origin = placed[0][1].T_world_from_model[:2, 3]
                s_max = float(np.linalg.norm(half)) * 2
                for s in np.arange(0.0, s_max, CLUTTER_STEP_M):
                    c = origin + s * u
                    if np.any(np.abs(hull + c) > half):
                        break
                    if all(polygon_gap(hull + c, p.footprint_xy) >= gap for _, p in placed):
                        xy = c
                        break
                if xy is not None:
                    break
            if xy is None:
                raise InputError(f"cannot fit {len(obj_ids)} objects tightly on a {TABLE_SIZE_M[0]}x{TABLE_SIZE_M[1]} "
                                 "m table; use fewer --objects or --clutter 0")
        t = np.array([xy[0], xy[1], -v[:, 2].min()])
        placed.append((oid, Placement(oid, make_T(R, t), r, hull + xy)))
    # Back to the caller's order (a repeated obj_id keeps its relative order).
    rest = list(placed)
    out = []
    for oid in obj_ids:
        j = next(j for j, (o, _) in enumerate(rest) if o == oid)
        out.append(rest.pop(j)[1])
    return out
