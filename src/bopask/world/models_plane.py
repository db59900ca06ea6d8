"""The support plane without depth: the plane under the posed models that they rest on.

Every support plane candidate is a facet of the convex hull of all posed model vertices with the camera
on its positive side (all objects above it). The winner touches the most objects (lowest vertex within
2 cm), then holds the most of them stably (centroid above their contact patch), then faces an upright
camera best. It is refined by least squares on each touching object's contact vertices, each object
weighted equally, so that pose errors of a few millimetres average out.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from bopask.errors import FrameSkipped
from bopask.geometry import transform_points
from bopask.io.models import ObjectModel
from bopask.world.fit import fit_plane_lsq, plane_basis
from bopask.world.frame import signed_towards_camera, world_from_plane
from bopask.world.plane import WorldEstimate

TOUCH_M = 0.02  # an object rests on the plane when its lowest vertex is this close (GT poses err by ~1 cm)
CONTACT_M = 0.004  # vertices this close to an object's lowest one form its contact patch
MAX_VERTICES = 1500  # per object, sampled for speed


def _stable(contact_xy: np.ndarray, centroid_xy: np.ndarray, tol_m: float = 0.005) -> bool:
    """Whether a centroid (2,) lies over the convex hull of contact points (M, 2) (within tol_m)."""
    if len(contact_xy) >= 3:
        try:
            eq = ConvexHull(contact_xy).equations
            if np.all(eq[:, :2] @ centroid_xy + eq[:, 2] <= tol_m):
                return True
        except QhullError:
            pass
    return bool(np.min(np.linalg.norm(contact_xy - centroid_xy, axis=1)) <= tol_m)


def _evaluate(n: np.ndarray, d: float, objs: list[np.ndarray], cents: list[np.ndarray]
              ) -> tuple[int, int, list[np.ndarray]]:
    """Objects touching the plane, how many of them stably, and each one's contact vertices (or empty)."""
    B = plane_basis(n)
    touching = stable = 0
    contacts = []
    for v, c in zip(objs, cents, strict=True):
        h = v @ n + d
        lo = h.min()
        if lo > TOUCH_M:
            contacts.append(v[:0])
            continue
        touching += 1
        cv = v[h <= lo + CONTACT_M]
        contacts.append(cv)
        stable += _stable(cv @ B.T, c @ B.T)
    return touching, stable, contacts


def world_from_models(T_cam_from_models: list[np.ndarray], models: list[ObjectModel], seed: int = 0) -> WorldEstimate:
    """World frame from posed models: poses T_cam_from_model (4, 4) [m] and their meshes, in the same order.

    Raises FrameSkipped when there is no object or the vertices span no volume.
    """
    if not models:
        raise FrameSkipped("no posed model to rest on a plane")
    rng = np.random.default_rng(seed)
    objs, cents = [], []
    for T, m in zip(T_cam_from_models, models, strict=True):
        v = m.vertices_m
        if len(v) > MAX_VERTICES:
            v = v[np.sort(rng.choice(len(v), MAX_VERTICES, replace=False))]
        objs.append(transform_points(T, v))
        cents.append(transform_points(T, m.vertices_m.mean(0)[None])[0])
    allv = np.concatenate(objs)
    try:
        hull = ConvexHull(allv)
    except QhullError as e:
        raise FrameSkipped(f"posed models span no volume ({e.__class__.__name__})") from None
    # Facet equations: n_out·x + off ≤ 0 inside; the support normal points inwards (objects above).
    eq = np.unique(np.round(hull.equations, 6), axis=0)
    eq = eq[eq[:, 3] < 0]  # the camera (origin) must be above the plane
    if len(eq) == 0:
        raise FrameSkipped("the camera is inside the convex hull of the posed models")
    # Objects touching each facet plane, all facets at once; stability only for the most-touching ones.
    starts = np.cumsum([0] + [len(v) for v in objs[:-1]])
    lows = np.minimum.reduceat(allv @ -eq[:, :3].T - eq[:, 3], starts, axis=0)  # (objects, facets)
    touch = (lows <= TOUCH_M).sum(0)
    best, best_key = None, None
    for row in eq[touch == touch.max()]:
        n, d = -row[:3], -row[3]
        touching, stable, contacts = _evaluate(n, d, objs, cents)
        key = (touching, stable, float(-n[1] - n[2]))
        if best_key is None or key > best_key:
            best, best_key = (n, d, contacts), key
    n, d, contacts = best
    for _ in range(3):
        pts = [c for c in contacts if len(c)]
        P = np.concatenate(pts)
        w = np.concatenate([np.full(len(c), 1.0 / len(c)) for c in pts])
        q = P - np.average(P, axis=0, weights=w)
        ev = np.linalg.eigvalsh((q * w[:, None]).T @ q / w.sum())
        if ev[1] < (0.01) ** 2:  # contacts on a line or a point: their plane is undetermined
            break
        n2, d2 = signed_towards_camera(*fit_plane_lsq(P, w))
        if n2 @ n < np.cos(np.radians(20)):
            break
        n, d = n2, d2
        _, _, contacts = _evaluate(n, d, objs, cents)
    touching, stable, contacts = _evaluate(n, d, objs, cents)
    P = np.concatenate([c for c in contacts if len(c)])
    T, height = world_from_plane(n, P)
    lows = np.array([(v @ n + d).min() for v in objs])
    resid = float(np.sqrt(np.mean(lows[lows <= TOUCH_M] ** 2)))
    return WorldEstimate(T, n, height, int(len(P)), resid, "models",
                         {"objects": len(objs), "resting_objects": touching, "stable_objects": stable})
