"""What grasp planning derives once and reuses, owned here rather than by the models and layouts it is
derived from: per mesh, model-frame arrays (surface samples, candidate sets) and its collider; per layout,
its objects' completed clouds, KD-trees and scored grasp sets.

An entry lives as long as the model or layout it was derived from (it is dropped when that object is
garbage collected), so one `GraspCache` can serve a whole process. With a `folder`, model-frame arrays
also persist on disk, where every worker process of a run finds them.
"""

from __future__ import annotations

import hashlib
import io
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from bopask.grasp.mesh_collision import MeshCollider
from bopask.grasp.single_view import ObjectCloud
from bopask.io.atomic import atomic_write_bytes, file_lock
from bopask.io.models import ObjectModel
from bopask.scene import Layout


@dataclass
class LayoutGraspCache:
    """One layout's derived grasp data, keyed by object key (obj_id, gt_idx) or by `grasp.api`'s keys."""

    clouds: dict[tuple[int, int], ObjectCloud] = field(default_factory=dict)  # mesh-less objects, completed
    sets: dict[tuple, object] = field(default_factory=dict)  # scored / NMS'ed grasp sets per object, pose, config
    cloud_trees: dict[tuple[int, int], tuple[np.ndarray, cKDTree | None]] = field(default_factory=dict)
    obstacle_trees: dict[tuple[int, int], tuple[np.ndarray, cKDTree | None]] = field(default_factory=dict)
    silhouette_bands: dict[tuple[int, int], np.ndarray] = field(default_factory=dict)  # capture objects' mask edges
    scene_tree: cKDTree | None = None  # over Layout.scene_points_world


class GraspCache:
    """Grasp data derived from models and layouts (see the module doc); `folder`: where model-frame arrays
    persist across processes (None: memory only)."""

    def __init__(self, folder: str | Path | None = None) -> None:
        self.folder = None if folder is None else Path(folder)
        self._models: dict[int, dict] = {}
        self._layouts: dict[int, LayoutGraspCache] = {}

    def _model_entry(self, model: ObjectModel) -> dict:
        key = id(model)
        if key not in self._models:
            self._models[key] = {}
            weakref.finalize(model, self._models.pop, key, None)
        return self._models[key]

    def layout(self, layout: Layout) -> LayoutGraspCache:
        """The layout's own cache."""
        key = id(layout)
        if key not in self._layouts:
            self._layouts[key] = LayoutGraspCache()
            weakref.finalize(layout, self._layouts.pop, key, None)
        return self._layouts[key]

    def model_arrays(self, model: ObjectModel, key: tuple, compute: Callable[[], tuple[np.ndarray, ...]]
                     ) -> tuple[np.ndarray, ...]:
        """`compute()` memoised per model and `key`, and with a folder on disk (keyed by the mesh itself and
        `key`), so that worker processes share it (once per dataset)."""
        memo = self._model_entry(model)
        if key in memo:
            return memo[key]
        if self.folder is None:
            memo[key] = tuple(compute())
            return memo[key]
        h = hashlib.sha1(repr(key).encode() + model.vertices_m.tobytes() + model.faces.tobytes()).hexdigest()[:24]
        path = self.folder / f"obj_{model.obj_id:06d}_{h}.npz"
        # Locked: a worker needing a model another is computing waits for it instead of computing it again.
        with file_lock(path.with_suffix(".lock")):
            if path.is_file():
                with np.load(path) as z:
                    memo[key] = tuple(z[f"a{i}"] for i in range(len(z.files)))
                return memo[key]
            val = tuple(compute())
            buf = io.BytesIO()
            np.savez(buf, **{f"a{i}": a for i, a in enumerate(val)})
            atomic_write_bytes(path, buf.getvalue())
        memo[key] = val
        return val

    def collider(self, model: ObjectModel) -> MeshCollider:
        """The model's mesh as a MeshCollider (model frame)."""
        memo = self._model_entry(model)
        if "collider" not in memo:
            memo["collider"] = MeshCollider(model.vertices_m, model.faces)
        return memo["collider"]


PROCESS_CACHE = GraspCache()  # memory only: what a caller that passes no cache shares with the others
