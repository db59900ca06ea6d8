"""Collision pieces of an object: its convex hull, or a voxel decomposition when the mesh is concave."""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import ConvexHull, QhullError

from bopask.sim.config import SimConfig

_SHELL_M = 0.003  # thickness given to each surface patch so that no piece is flat
_SAMPLES = 6000


def _hull_vertices(points: np.ndarray) -> tuple[np.ndarray, float] | None:
    """Vertices (H, 3) and volume [m³] of the hull of points (N, 3); None when degenerate."""
    if len(points) < 4:
        return None
    try:
        hull = ConvexHull(points)
    except QhullError:
        return None
    if hull.volume < 1e-9:
        return None
    return points[hull.vertices], float(hull.volume)


def mesh_volume_m3(mesh: trimesh.Trimesh) -> float:
    """Enclosed volume [m³]; the hull's for a mesh that is not watertight."""
    return abs(float(mesh.volume)) if mesh.is_watertight else float(mesh.convex_hull.volume)


def collision_pieces(mesh: trimesh.Trimesh, cfg: SimConfig, seed: int = 0) -> list[tuple[np.ndarray, float]]:
    """Convex pieces [(vertices (H, 3) [m] in the model frame, volume [m³])] covering the mesh surface.

    A nearly convex mesh (volume / hull volume ≥ cfg.convex_ratio) is its hull. A concave one (a bowl,
    a mug) is cut by a grid of cfg.piece_size_m cells; each cell's surface samples, thickened inwards by
    3 mm and overlapping its neighbours by as much, give one hull, so cavities stay open.
    """
    hull = _hull_vertices(np.asarray(mesh.vertices, float))
    if hull is None:
        return []
    if mesh.is_watertight and abs(float(mesh.volume)) / hull[1] >= cfg.convex_ratio:
        return [hull]
    pts, face_idx = trimesh.sample.sample_surface(mesh, _SAMPLES, seed=seed)
    normals = np.asarray(mesh.face_normals)[face_idx]
    pts = np.concatenate([pts, pts - normals * _SHELL_M])
    size = cfg.piece_size_m
    origin = pts.min(0)
    cells = np.unique(np.floor((pts - origin) / size).astype(np.int64), axis=0)
    lo = origin + cells * size - _SHELL_M  # neighbouring cells overlap so that no gap opens between pieces
    hi = lo + size + 2 * _SHELL_M
    pieces = []
    for a, b in zip(lo, hi, strict=True):
        piece = _hull_vertices(pts[np.all((pts >= a) & (pts <= b), axis=1)])
        if piece is not None:
            pieces.append(piece)
    return pieces or [hull]
