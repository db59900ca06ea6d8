"""Truth for grasp tests (no tests here): posed meshes, gripper lattices, the Must-show counts, and the
two-contact force-closure margin (`friction_cone_margin`)."""

from __future__ import annotations

import numpy as np
import open3d as o3d
import trimesh
from scipy.spatial import cKDTree

from bopask.geometry import transform_points
from bopask.grasp.api import GraspConfig, grasp_candidates, object_grasps
from bopask.grasp.force_closure import cone_margin
from bopask.grasp.gripper import FRANKA_HAND, gripper_boxes

GRIPPER = FRANKA_HAND


class Truth:
    """Posed GT meshes of a frame in some world frame: distances, smooth normals, occupancy."""

    def __init__(self, meshes: list[trimesh.Trimesh]) -> None:
        self.meshes = meshes
        self.scenes = []
        for m in meshes:
            s = o3d.t.geometry.RaycastingScene()
            s.add_triangles(o3d.core.Tensor(np.asarray(m.vertices, np.float32)),
                            o3d.core.Tensor(np.asarray(m.faces, np.uint32)))
            self.scenes.append(s)
        self.dense = [trimesh.sample.sample_surface(m, 40000, seed=123) for m in meshes]
        self.trees = [cKDTree(d[0]) for d in self.dense]

    def closest(self, i: int, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distances (N,) [m] to mesh i and its normals (N, 3) at the closest points: the closest face's
        normal averaged with the faces within 3 mm (a finger pad feels no single facet of a scan)."""
        r = self.scenes[i].compute_closest_points(o3d.core.Tensor(p.astype(np.float32)))
        cp, tri = r["points"].numpy().astype(float), r["primitive_ids"].numpy()
        m = self.meshes[i]
        face = self.dense[i][1]
        fn = np.asarray(m.face_normals)
        n = fn[tri] + np.array([fn[face[h]].sum(0) if h else np.zeros(3)
                                for h in self.trees[i].query_ball_point(cp, 0.003)])
        return np.linalg.norm(cp - p, axis=1), n / np.linalg.norm(n, axis=1, keepdims=True)

    def distance(self, i: int, p: np.ndarray) -> np.ndarray:
        """Unsigned distances (N,) [m] of points (N, 3) to mesh i."""
        return self.scenes[i].compute_distance(o3d.core.Tensor(p.astype(np.float32))).numpy()

    def inside(self, i: int, p: np.ndarray) -> np.ndarray:
        return self.scenes[i].compute_occupancy(o3d.core.Tensor(p.astype(np.float32))).numpy() > 0


def gripper_lattice(T_world_from_grasp: np.ndarray, width_m: float, step: float = 0.003) -> np.ndarray:
    """Points (M, 3) filling every gripper box (fingers, palm, corridor) of a grasp, world frame."""
    c, h = gripper_boxes(GRIPPER.opening_m(np.array([width_m])), GRIPPER)
    pts = []
    for b in range(c.shape[1]):
        axes = [np.linspace(-h[0, b, k], h[0, b, k], max(2, int(np.ceil(2 * h[0, b, k] / step)) + 1)) for k in range(3)]
        pts.append(np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3) + c[0, b])
    return transform_points(T_world_from_grasp, np.concatenate(pts))


def check(truth: Truth, i: int, grasps: list, table_z: float = 0.0) -> dict[str, int]:
    """Counts over grasps on object i: contacts within 5 mm, force closure (μ = 0.5) with the mesh's
    normals at the contacts, no lattice point inside another mesh, none below the table."""
    out = {"n": 0, "contacts": 0, "force_closure": 0, "object_free": 0, "table_free": 0}
    for g in grasps:
        out["n"] += 1
        dist, n = truth.closest(i, g.contacts_world)
        out["contacts"] += bool(np.all(dist <= 0.005))
        out["force_closure"] += bool(friction_cone_margin(g.contacts_world[None], n[None], 0.5)[0] >= 0)
        lat = gripper_lattice(g.T_world_from_grasp, g.width_m)
        out["object_free"] += not any(truth.inside(j, lat).any() for j in range(len(truth.meshes)) if j != i)
        out["table_free"] += bool(lat[:, 2].min() >= table_z)
    return out


def fits_gripper(mesh: trimesh.Trimesh) -> bool:
    """Some horizontal width of the object (rotating calipers on its plan's hull) fits between the open
    fingers with clearance: the object can be picked from above."""
    xy = mesh.vertices[:, :2]
    ang = np.deg2rad(np.arange(0, 180, 2))
    widths = np.ptp(xy @ np.stack([np.cos(ang), np.sin(ang)]), axis=0)
    return bool(widths.min() <= GRIPPER.max_width_m - 2 * GRIPPER.clearance_m)


def boxed_in(layout, truth: Truth, i: int, cfg: GraspConfig) -> bool:
    """Every grasp candidate of object i truly meets another mesh: a point of its 3 mm lattice is inside
    one or within 1 mm (the collision tolerance) + 2.6 mm (the lattice's half cell diagonal) of it."""
    for g in grasp_candidates(layout, i, GRIPPER, cfg):
        lat = gripper_lattice(g.T_world_from_grasp, g.width_m)
        if not any(truth.inside(j, lat).any() or truth.distance(j, lat).min() < 0.0037
                   for j in range(len(truth.meshes)) if j != i):
            return False
    return True


def summarise(layout, truth: Truth, cfg: GraspConfig, table_z: float = 0.0) -> tuple[dict, list[int]]:
    total = {"n": 0, "contacts": 0, "force_closure": 0, "object_free": 0, "table_free": 0}
    missing = []
    for i in range(len(layout.objects)):
        gs = object_grasps(layout, i, GRIPPER, cfg)
        for k, v in check(truth, i, gs, table_z).items():
            total[k] += v
        if not gs and fits_gripper(truth.meshes[i]) and not boxed_in(layout, truth, i, cfg):
            missing.append(layout.objects[i].obj_id)
    return total, missing


def assert_rates(total: dict, rate: float = 0.98, free_rate: float = 1.0) -> None:
    """At least `rate` of the grasps have both contacts on the mesh and pass its friction cone; at least
    `free_rate` (meshes: all) meet no other mesh and stay above the table."""
    assert total["n"] > 0
    for k, r in (("contacts", rate), ("force_closure", rate), ("object_free", free_rate), ("table_free", free_rate)):
        assert total[k] >= r * total["n"], (k, total)


def friction_cone_margin(contacts: np.ndarray, normals: np.ndarray, mu: float) -> np.ndarray:
    """Margin (G,) in (−∞, 1]: 1 − (larger cone angle) / atan(μ); the grasp is force-closure iff ≥ 0.

    contacts: (G, 2, 3) [m] left, right; normals: (G, 2, 3) unit outward normals there.
    """
    d = contacts[:, 1] - contacts[:, 0]
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    cos_l = np.einsum("gi,gi->g", -normals[:, 0], d)  # inward normal at left vs. line towards right
    cos_r = np.einsum("gi,gi->g", normals[:, 1], d)  # inward normal at right (−n) vs. line towards left (−d)
    return cone_margin(np.minimum(cos_l, cos_r), mu)
