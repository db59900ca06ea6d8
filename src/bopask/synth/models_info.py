"""models_info.json (as BOP writes it, mm) and objects.json (names and descriptions) of the catalogue.

objects.json maps each obj_id (string key, as in models_info.json) to
  {"name": "soup can", "kind": "box"|"can"|"bottle"|"jar"|"bowl", "color_name": "red",
   "color_rgb": [r, g, b], "short": "the red soup can", "long": "<one sentence>",
   "size_mm": [x, y, z] (model frame, z = up when standing),
   "parts": [{"name": "label", "color_rgb": [r, g, b], "z_from_fraction": 0.3}, ...]}
`parts` are colour bands from a fraction of the height upwards (a cap, a lid, a label), base first.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull
from scipy.spatial.distance import pdist

from bopask.synth.meshes import SynthModel

# 180° turns about the model axes: the symmetries of a uniformly coloured box (4x4 row-major, mm).
_BOX_SYMMETRIES = [np.diag([1.0, -1.0, -1.0, 1.0]), np.diag([-1.0, 1.0, -1.0, 1.0]), np.diag([-1.0, -1.0, 1.0, 1.0])]


def diameter_mm(vertices_mm: np.ndarray) -> float:
    """Largest distance between two vertices (V, 3) [mm], as bop_toolkit's calc_pts_diameter."""
    hull = vertices_mm[ConvexHull(vertices_mm).vertices]
    return float(pdist(hull).max())


def model_info(m: SynthModel) -> dict:
    """One models_info.json entry [mm]."""
    lo, hi = m.vertices_mm.min(0), m.vertices_mm.max(0)
    e: dict = {"diameter": round(diameter_mm(m.vertices_mm), 6)}
    for ax, a, s in zip("xyz", lo, hi - lo, strict=True):
        e[f"min_{ax}"] = round(float(a), 6)
        e[f"size_{ax}"] = round(float(s), 6)
    if m.revolved:
        e["symmetries_continuous"] = [{"axis": [0, 0, 1], "offset": [0, 0, 0]}]
    else:
        e["symmetries_discrete"] = [[float(x) for x in S.ravel()] for S in _BOX_SYMMETRIES]
    return e


def models_info(models: dict[int, SynthModel]) -> dict[str, dict]:
    """models_info.json of all models, keyed by obj_id."""
    return {str(oid): model_info(m) for oid, m in sorted(models.items())}


def objects_json(models: dict[int, SynthModel]) -> dict[str, dict]:
    """objects.json: names and descriptions of all models, keyed by obj_id (format in the module docstring)."""
    out = {}
    for oid, m in sorted(models.items()):
        it = m.item
        out[str(oid)] = {"name": it.name, "kind": it.kind, "color_name": it.color_name, "color_rgb": list(it.color),
                         "short": it.short, "long": it.long, "size_mm": list(it.size_mm),
                         "parts": [{"name": n, "color_rgb": list(c), "z_from_fraction": z}
                                   for z, c, n in sorted(it.parts)]}
    return out
