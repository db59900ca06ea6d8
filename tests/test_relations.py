"""Spatial, depth, instance and blocker relations against hand-built geometry with known answers."""

from __future__ import annotations

import numpy as np

from bopask.relations.depth import depth_matrix
from bopask.relations.instances import instance_qualifiers
from bopask.relations.spatial import RelationConfig, spatial_matrix, table_axes
from helpers_qa import K, camera_looking_at, cluttered_layout

CFG = RelationConfig()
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


def test_blockers_of_a_boxed_in_target_and_of_a_free_object() -> None:
    from bopask.grasp.api import colliding_objects, grasp_candidates
    from bopask.relations.blockers import blockers_of

    lay = cluttered_layout()
    bl = blockers_of(lay, 0)
    assert bl, "a target boxed in 5 mm from its neighbours must need clearing"
    assert set(bl) == {1, 2, 3, 4}  # the four neighbours
    hit = set()
    for g in grasp_candidates(lay, 0):
        h = colliding_objects(lay, 0, g)
        assert h, "every candidate of a target that needs clearing collides"
        hit |= set(h)
    assert hit == set(bl)
    assert blockers_of(lay, 5) is None  # alone on the table: nothing to clear

