"""Object models: BOP PLY meshes (mm) and models_info.json, loaded once, held in metres."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import trimesh

from bopask.errors import InputError
from bopask.geometry import is_rotation
from bopask.io.images import int_key, json_numbers, read_json

# A mesh's largest extent may differ from models_info's largest size by this factor before its units
# (or the info) are suspect: models_eval resamples, so the two never agree exactly.
MAX_EXTENT_RATIO = 1.5


@dataclass(frozen=True)
class ModelInfo:
    """models_info.json entry, in metres. Symmetries as 4x4 transforms of the model frame."""

    obj_id: int
    diameter_m: float
    bbox_min_m: np.ndarray  # (3,)
    bbox_size_m: np.ndarray  # (3,)
    symmetries_discrete: tuple[np.ndarray, ...] = ()
    symmetries_continuous: tuple[dict, ...] = ()

    @staticmethod
    def from_json(obj_id: int, d: dict, path: Path) -> ModelInfo:
        """One models_info.json entry (mm) in metres; InputError naming `path` when a key is missing or bad."""
        if not isinstance(d, dict):
            raise InputError(f"object {obj_id}: entry must be an object, got {d!r}", path)
        try:
            mn = json_numbers([d["min_x"], d["min_y"], d["min_z"]], 3) * 1e-3
            sz = json_numbers([d["size_x"], d["size_y"], d["size_z"]], 3) * 1e-3
            diam = json_numbers(d["diameter"], 1)[0] * 1e-3
        except KeyError as e:
            raise InputError(f"object {obj_id}: missing key {e}", path) from None
        except ValueError as e:
            raise InputError(f"object {obj_id}: min_*, size_* and diameter must be numbers ({e})", path) from None
        disc = []
        try:
            for s in d.get("symmetries_discrete", []):
                T = json_numbers(s, 16).reshape(4, 4)
                T[:3, 3] *= 1e-3
                disc.append(T)
            cont = tuple(
                {"axis": json_numbers(s["axis"], 3).tolist(), "offset_m": (json_numbers(s["offset"], 3) * 1e-3).tolist()}
                for s in d.get("symmetries_continuous", [])
            )
        except (KeyError, TypeError, ValueError):
            raise InputError(f"object {obj_id}: symmetries must be 16-number matrices and "
                             "{axis, offset} triples", path) from None
        for T in disc:
            if not (np.all(np.isfinite(T)) and is_rotation(T[:3, :3], tol=0.05) and np.allclose(T[3], [0, 0, 0, 1])):
                raise InputError(f"object {obj_id}: a discrete symmetry is not a rigid transform", path)
        for c in cont:
            a = np.asarray(c["axis"])
            if not (np.all(np.isfinite(a)) and np.linalg.norm(a) > 1e-6 and np.all(np.isfinite(c["offset_m"]))):
                raise InputError(f"object {obj_id}: a continuous symmetry's axis must be a finite non-zero vector",
                                 path)
        if not np.all(np.isfinite(mn)):
            raise InputError(f"object {obj_id}: min_x, min_y, min_z must be finite, got {mn * 1e3} mm", path)
        if not (np.all(np.isfinite(sz)) and np.all(sz > 0)):
            raise InputError(f"object {obj_id}: size must be positive, got {sz * 1e3} mm", path)
        if not (np.isfinite(diam) and diam > 0):
            raise InputError(f"object {obj_id}: diameter must be positive, got {diam * 1e3} mm", path)
        return ModelInfo(obj_id, diam, mn, sz, tuple(disc), cont)


@dataclass
class ObjectModel:
    """A mesh in its model frame [m], with per-vertex colour when the PLY has it."""

    obj_id: int
    vertices_m: np.ndarray  # (V, 3) float64
    faces: np.ndarray  # (F, 3) int64
    info: ModelInfo
    vertex_colors: np.ndarray | None = None  # (V, 3) uint8

    @cached_property
    def mesh(self) -> trimesh.Trimesh:
        """trimesh view of the model [m] (no processing, so vertex order is kept)."""
        return trimesh.Trimesh(self.vertices_m, self.faces, process=False)

    @cached_property
    def vertex_normals(self) -> np.ndarray:
        """Unit vertex normals (V, 3) in the model frame."""
        return np.asarray(self.mesh.vertex_normals)


def load_ply(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Vertices (V, 3) [file units], triangle faces (F, 3), vertex colours (V, 3) uint8 or None."""
    try:
        m = trimesh.load(path, file_type="ply", process=False, force="mesh")
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except Exception as e:  # trimesh raises many types for a broken PLY
        raise InputError(f"unreadable PLY ({e.__class__.__name__}: {e})", path) from None
    if not isinstance(m, trimesh.Trimesh) or len(m.vertices) == 0 or len(m.faces) == 0:
        raise InputError("PLY holds no triangle mesh", path)
    v, f = np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)
    if not np.all(np.isfinite(v)):
        raise InputError(f"{int(np.sum(~np.isfinite(v).all(1)))} vertices are NaN or infinite", path)
    if f.min() < 0 or f.max() >= len(v):
        raise InputError(f"faces index vertices {f.min()}..{f.max()} but the PLY has {len(v)}", path)
    if np.ptp(v, axis=0).max() <= 0:
        raise InputError("mesh has zero extent (every vertex at one point)", path)
    colors = None
    vc = getattr(m.visual, "vertex_colors", None)
    if m.visual.kind == "vertex" and vc is not None and len(vc) == len(m.vertices):
        colors = np.asarray(vc)[:, :3].astype(np.uint8)
    return v, f, colors


def write_ply(path: Path, vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray,
              colors: np.ndarray) -> None:
    """Binary little-endian PLY as BOP ships models: x y z nx ny nz red green blue, face lists."""
    path.parent.mkdir(parents=True, exist_ok=True)
    V, F = len(vertices), len(faces)
    header = (
        "ply\nformat binary_little_endian 1.0\ncomment bopask synth\n"
        f"element vertex {V}\nproperty float x\nproperty float y\nproperty float z\n"
        "property float nx\nproperty float ny\nproperty float nz\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\n"
        f"element face {F}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    vdt = np.dtype([("p", "<f4", 3), ("n", "<f4", 3), ("c", "u1", 3)])
    va = np.empty(V, vdt)
    va["p"], va["n"], va["c"] = vertices, normals, colors
    fdt = np.dtype([("k", "u1"), ("i", "<i4", 3)])
    fa = np.empty(F, fdt)
    fa["k"], fa["i"] = 3, faces
    with open(path, "wb") as f:
        f.write(header.encode("ascii"))
        f.write(va.tobytes())
        f.write(fa.tobytes())


class ModelSet:
    """The models/ folder of a BOP dataset: info read at once, meshes loaded on first use."""

    def __init__(self, models_dir: Path) -> None:
        self.dir = Path(models_dir)
        info_path = self.dir / "models_info.json"
        raw = read_json(info_path)
        if not isinstance(raw, dict):
            raise InputError("models_info.json must map object ids to entries", info_path)
        self.info: dict[int, ModelInfo] = {}
        for k, v in raw.items():
            oid = int_key(k, "object id", info_path)
            self.info[oid] = ModelInfo.from_json(oid, v, info_path)
        self._models: dict[int, ObjectModel] = {}

    @property
    def obj_ids(self) -> list[int]:
        """Object ids of models_info.json, sorted."""
        return sorted(self.info)

    def path(self, obj_id: int) -> Path:
        """The mesh file `obj_{obj_id:06d}.ply` (present or not)."""
        return self.dir / f"obj_{obj_id:06d}.ply"

    def __contains__(self, obj_id: int) -> bool:
        return obj_id in self.info

    def get(self, obj_id: int) -> ObjectModel:
        """The mesh of `obj_id`, in metres (loaded and cached on first call)."""
        if obj_id not in self.info:
            raise InputError(f"object {obj_id} not in models_info.json (have {self.obj_ids})",
                             self.dir / "models_info.json")
        if obj_id not in self._models:
            v, f, c = load_ply(self.path(obj_id))
            info = self.info[obj_id]
            ratio = float(np.ptp(v, axis=0).max() * 1e-3 / info.bbox_size_m.max())
            if not 1 / MAX_EXTENT_RATIO <= ratio <= MAX_EXTENT_RATIO:
                raise InputError(f"mesh extent is {ratio:.3g} x object {obj_id}'s size in models_info.json: "
                                 "the PLY must be in millimetres, as the info", self.path(obj_id))
            self._models[obj_id] = ObjectModel(obj_id, v * 1e-3, f, self.info[obj_id], c)
        return self._models[obj_id]


__all__ = ["ModelInfo", "ObjectModel", "ModelSet", "load_ply", "write_ply"]
