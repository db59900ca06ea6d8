"""Spatial, depth, instance and blocker relations against hand-built geometry with known answers."""

from __future__ import annotations

import numpy as np
import trimesh

from bopask.geometry import make_T
from bopask.io.models import ModelInfo, ObjectModel
from bopask.relations.depth import depth_matrix
from bopask.relations.instances import instance_qualifiers
from bopask.relations.spatial import RelationConfig, spatial_matrix, table_axes
from bopask.scene import Layout, SceneObject, View

K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])
CFG = RelationConfig()


def camera_looking_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """T_world_from_cam (OpenCV axes) for a camera at eye looking at target, world z up."""
    z = (target - eye) / np.linalg.norm(target - eye)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return make_T(np.stack([x, y, z], axis=1), eye)


T_WC = camera_looking_at(np.array([0.0, -0.8, 0.6]), np.array([0.0, 0.0, 0.0]))


def boxes(centers: list[tuple[float, float, float]], half: float = 0.03) -> tuple[np.ndarray, np.ndarray]:
    c = np.array(centers, float)
    return c - half, c + half


def test_table_axes_of_a_tilted_camera() -> None:
    right, fwd = table_axes(T_WC)
    assert np.allclose(right, [1, 0, 0], atol=1e-9) and np.allclose(fwd, [0, 1, 0], atol=1e-9)


def test_left_right_front_behind_above_below() -> None:
    # 0 left, 1 right (same row); 2 far behind 0; 3 stacked on 1; 4 within the margin of 0 laterally.
    lo, hi = boxes([(-0.2, 0, 0.03), (0.2, 0, 0.03), (-0.2, 0.3, 0.03), (0.2, 0, 0.09), (-0.19, 0.15, 0.03)])
    M = spatial_matrix(lo, hi, T_WC, K, CFG)
    assert M["left_of"][0, 1] == 1 and M["right_of"][0, 1] == 0 and M["right_of"][1, 0] == 1
    assert M["in_front_of"][0, 1] == -1  # same distance along the table: not asked
    assert M["behind"][2, 0] == 1 and M["in_front_of"][2, 0] == 0 and M["in_front_of"][0, 2] == 1
    assert M["above"][3, 1] == 1 and M["below"][1, 3] == 1 and M["above"][1, 3] == 0
    assert M["above"][0, 1] == 0 and M["above"][1, 0] == 0  # both on the table: neither is above
    assert M["left_of"][0, 4] == -1 and M["left_of"][4, 0] == -1  # 1 cm apart: ambiguous
    assert np.all(np.diagonal(M["left_of"]) == -1)


def test_depth_order_from_distance_to_camera() -> None:
    c = np.array([[0, 0, 0.03], [0, 0.3, 0.03], [0.01, 0.01, 0.03]])
    M = depth_matrix(c, T_WC, CFG)
    assert M["farther"][1, 0] == 1 and M["closer"][0, 1] == 1 and M["farther"][0, 1] == 0
    assert M["farther"][0, 2] == -1  # within the margin


def test_instance_qualifiers() -> None:
    ids = np.array([7, 7, 3, 5, 5])
    c = np.array([[-0.2, 0, 0], [0.2, 0, 0], [0, 0, 0], [0, 0.1, 0], [0.005, 0.105, 0]])
    q = instance_qualifiers(ids, c, T_WC, CFG)
    assert "leftmost" in q[0] and "rightmost" in q[1] and "leftmost" not in q[1]
    assert q[2] == []  # unique: no qualifier needed
    assert q[3] is None and q[4] is None  # twins closer than the margins: cannot be told apart


def _box_model(obj_id: int, size: tuple[float, float, float]) -> ObjectModel:
    m = trimesh.creation.box(extents=size)
    m = m.subdivide().subdivide()
    v = np.asarray(m.vertices) + [0, 0, size[2] / 2]
    info = ModelInfo(obj_id, float(np.linalg.norm(size)), v.min(0), v.max(0) - v.min(0))
    return ObjectModel(obj_id, v, np.asarray(m.faces), info)


def cluttered_layout() -> Layout:
    """A 4 cm target boxed in by eight tall 6 cm boxes 5 mm away, and one object far off on its own."""
    objs = [SceneObject(1, 0, make_T(np.eye(3), [0, 0, 0]), _box_model(1, (0.04, 0.04, 0.08)))]
    pitch = 0.02 + 0.005 + 0.03
    for k, (dx, dy) in enumerate([(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1) if (a, b) != (0, 0)]):
        objs.append(SceneObject(2 + k, 0, make_T(np.eye(3), [dx * pitch, dy * pitch, 0]),
                                _box_model(2 + k, (0.06, 0.06, 0.14))))
    objs.append(SceneObject(20, 0, make_T(np.eye(3), [0.4, 0.3, 0]), _box_model(20, (0.05, 0.05, 0.08))))
    view = View(0, K, 640, 480, camera_looking_at(np.array([0.1, -0.7, 0.7]), np.array([0.1, 0.1, 0.0])),
                {i: 0 for i in range(len(objs))})
    return Layout("test/cluttered", objs, [view])


def test_blockers_of_a_boxed_in_target_and_of_a_free_object() -> None:
    from bopask.grasp.api import colliding_objects, grasp_candidates
    from bopask.relations.blockers import blockers_of

    lay = cluttered_layout()
    bl = blockers_of(lay, 0)
    assert bl, "a target boxed in 5 mm from its neighbours must need clearing"
    assert set(bl) <= set(range(1, 9))
    hit = set()
    for g in grasp_candidates(lay, 0):
        h = colliding_objects(lay, 0, g)
        assert h, "every candidate of a target that needs clearing collides"
        hit |= set(h)
    assert hit == set(bl)
    assert blockers_of(lay, 9) is None  # alone on the table: nothing to clear

