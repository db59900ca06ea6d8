"""Closed triangle meshes of the catalogue's objects, in millimetres, centred on their bounding box.

Boxes are trimesh boxes; cans, bottles, jars and bowls are profiles (radius, height) revolved about the
model z axis (a bowl's profile runs out along the base, up the outer wall, over the rim and back down
the inner wall, so the bowl is a closed solid with a wall). Model frame: z = the object's up axis when
it stands; the origin is the centre of the bounding box, as in BOP models.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from bopask.synth.catalogue import CatalogueItem

SECTIONS = 48  # facets around a revolved object

# Profiles as (radius / max radius, height / total height), from the axis at the base to the axis at the top.
_PROFILES: dict[str, list[tuple[float, float]]] = {
    "can": [(0.0, 0.0), (0.96, 0.0), (1.0, 0.02), (1.0, 0.98), (0.96, 1.0), (0.0, 1.0)],
    "bottle": [(0.0, 0.0), (0.95, 0.0), (1.0, 0.03), (1.0, 0.55), (0.8, 0.68), (0.42, 0.78), (0.36, 0.8),
               (0.36, 0.82), (0.42, 0.82), (0.42, 1.0), (0.0, 1.0)],
    "jar": [(0.0, 0.0), (0.95, 0.0), (1.0, 0.04), (1.0, 0.76), (0.9, 0.8), (0.9, 0.82), (0.97, 0.82),
            (0.97, 1.0), (0.0, 1.0)],
    "bowl": [(0.0, 0.0), (0.5, 0.0), (0.55, 0.1), (0.8, 0.55), (1.0, 1.0), (0.95, 1.0), (0.76, 0.58),
             (0.5, 0.2), (0.0, 0.2)],
}


@dataclass(frozen=True)
class SynthModel:
    """One catalogue object as a mesh [mm] with colours per vertex (for the PLY) and per face (for shading)."""

    obj_id: int
    item: CatalogueItem
    vertices_mm: np.ndarray  # (V, 3) float64, model frame
    faces: np.ndarray  # (F, 3) int64, outward winding
    normals: np.ndarray  # (V, 3) unit vertex normals
    vertex_colors: np.ndarray  # (V, 3) uint8
    face_colors: np.ndarray  # (F, 3) uint8

    @property
    def vertices_m(self) -> np.ndarray:
        """Vertices (V, 3) [m]."""
        return self.vertices_mm * 1e-3

    @property
    def revolved(self) -> bool:
        """Whether the mesh is a revolved profile (can, bottle, jar, bowl) rather than a box."""
        return self.item.kind != "box"


def _with_rings(profile: np.ndarray, z_fracs: list[float]) -> np.ndarray:
    """Insert profile points where a colour band starts, so that band edges fall on mesh rings."""
    out = [profile[0]]
    for a, b in zip(profile[:-1], profile[1:], strict=True):
        for z in sorted(z_fracs, reverse=bool(b[1] < a[1])):
            if min(a[1], b[1]) < z < max(a[1], b[1]):
                s = (z - a[1]) / (b[1] - a[1])
                out.append(a + s * (b - a))
        out.append(b)
    return np.array(out)


def _band_colors(item: CatalogueItem, z_frac: np.ndarray) -> np.ndarray:
    """Colour (N, 3) uint8 of points at height fractions z_frac (N,): the last band started below them."""
    colors = np.tile(np.array(item.color, np.uint8), (len(z_frac), 1))
    for start, rgb, _ in sorted(item.parts):
        colors[z_frac >= start - 1e-9] = rgb
    return colors


def build_mesh(item: CatalogueItem) -> trimesh.Trimesh:
    """The closed mesh [mm] of a catalogue item, standing on z = 0 (not yet centred)."""
    sx, sy, sz = item.size_mm
    if item.kind == "box":
        return trimesh.creation.box(extents=(sx, sy, sz), transform=trimesh.transformations.translation_matrix(
            (0.0, 0.0, sz / 2)))
    prof = _with_rings(np.array(_PROFILES[item.kind]), [p[0] for p in item.parts])
    mesh = trimesh.creation.revolve(prof * [sx / 2, sz], sections=SECTIONS)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def make_model(obj_id: int, item: CatalogueItem) -> SynthModel:
    """Mesh, normals and colours of one catalogue item, centred on its bounding box [mm]."""
    mesh = build_mesh(item)
    z_frac = np.asarray(mesh.vertices[:, 2]) / item.size_mm[2]
    face_z = np.asarray(mesh.triangles_center[:, 2]) / item.size_mm[2]
    center = mesh.bounds.mean(0)
    return SynthModel(obj_id, item, np.asarray(mesh.vertices, float) - center, np.asarray(mesh.faces, np.int64),
                      np.asarray(mesh.vertex_normals, float), _band_colors(item, z_frac), _band_colors(item, face_z))
