"""Depth-free support plane from posed models, and the world frame on the real LM-O frame 3."""

from __future__ import annotations

import numpy as np
import pytest

from bopask.errors import FrameSkipped
from bopask.geometry import transform_points
from bopask.io.bop import BopDataset, T_world_from_cam
from bopask.world.models_plane import world_from_models
from bopask.world.plane import world_from_depth


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b, -1, 1))))


def test_models_plane_matches_synth_truth(synth_root):
    ds = BopDataset(synth_root)
    for sid in ds.scene_ids("test"):
        fr = ds.scene("test", sid).frame(ds.scene("test", sid).im_ids[0])
        T_wc = T_world_from_cam(fr.camera)
        est = world_from_models([i.T_cam_from_model for i in fr.instances],
                                [ds.models.get(i.obj_id) for i in fr.instances])
        assert est.source == "models"
        assert _angle(est.table_normal_cam, T_wc[2, :3]) < 0.5
        assert abs(est.camera_height_m - T_wc[2, 3]) < 0.005
        assert est.extras["resting_objects"] == len(fr.instances)


def test_models_plane_needs_objects():
    with pytest.raises(FrameSkipped):
        world_from_models([], [])


@pytest.fixture(scope="module")
def lmo3(lmo_root):
    ds = BopDataset(lmo_root)
    fr = ds.scene("test", 2).frame(3)
    return ds, fr


def _lowest_heights(T_wc: np.ndarray, ds: BopDataset, fr) -> np.ndarray:
    return np.array([transform_points(T_wc @ i.T_cam_from_model, ds.models.get(i.obj_id).vertices_m)[:, 2].min()
                     for i in fr.instances])


def test_lmo_frame3_objects_rest_on_the_depth_plane(lmo3):
    ds, fr = lmo3
    est = world_from_depth(fr.depth_m(), fr.camera.K)
    low = _lowest_heights(est.T_world_from_cam, ds, fr)
    assert np.all(np.abs(low) <= 0.02), low
    assert np.all(low >= -0.02), low
    assert 0.5 < est.camera_height_m < 1.5


def test_lmo_frame3_depth_free_agrees_with_depth(lmo3):
    ds, fr = lmo3
    depth = world_from_depth(fr.depth_m(), fr.camera.K)
    models = world_from_models([i.T_cam_from_model for i in fr.instances],
                               [ds.models.get(i.obj_id) for i in fr.instances])
    assert _angle(depth.table_normal_cam, models.table_normal_cam) <= 3.0
    assert abs(depth.camera_height_m - models.camera_height_m) < 0.03
    low = _lowest_heights(models.T_world_from_cam, ds, fr)
    assert np.all(np.abs(low) <= 0.02), low
