"""Masks from files, renders of the posed models (checked against BOP's own files and gt_info), segmenters."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bopask.errors import InputError
from bopask.io.bop import BopDataset
from bopask.perception.masks import frame_masks, instance_image, instance_masks
from helpers_segmenters import MaskRCNNSegmenter


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


def test_rendered_masks_match_the_mask_files(synth_root, tmp_path):
    ds = BopDataset(synth_root)
    fr = ds.scene("test", 0).frame(0)
    files_full, files_vis = frame_masks(fr, ds.models)
    assert np.array_equal(files_vis[0], fr.mask(fr.instances[0].gt_idx, visible=True))
    # The same frame where no mask file can be found: rendered, with and without its depth.
    bare = dataclasses.replace(fr, scene_dir=tmp_path)
    full, vis = frame_masks(bare, ds.models, fr.depth_m())
    _, vis_zbuf = frame_masks(dataclasses.replace(bare, depth_path=None), ds.models)
    for k in range(len(fr.instances)):
        assert _iou(full[k], files_full[k]) > 0.97
        if files_vis[k].sum() > 200:
            assert _iou(vis[k], files_vis[k]) > 0.9
            assert _iou(vis_zbuf[k], files_vis[k]) > 0.9


def test_lmo_rendered_visible_masks_match_gt_info(lmo_root):
    ds = BopDataset(lmo_root)
    fr = ds.scene("test", 2).frame(3)  # no mask files in the sample: rendered against the real depth
    full, vis = frame_masks(fr, ds.models)
    for k, inst in enumerate(fr.instances):
        gi = inst.gt_info
        assert abs(int(vis[k].sum()) - gi.px_count_visib) <= max(30, 0.03 * gi.px_count_visib)
        assert full[k].sum() >= vis[k].sum()


def test_instance_image_and_masks_round_trip():
    H, W = 20, 30
    a = np.zeros((H, W), bool)
    a[2:10, 2:10] = True
    b = np.zeros((H, W), bool)
    b[5:15, 5:20] = True
    img, labels = instance_image([(a, 0.6, "cup"), (b, 0.9, "box"), (b, 0.3, "weak")], (H, W))
    assert labels == {1: "box", 2: "cup"}  # by descending score; below 0.5 dropped
    assert np.array_equal(img == 1, b) and np.array_equal(img == 2, a & ~b)
    ids, masks = instance_masks(img)
    assert ids == [1, 2] and masks.shape == (2, H, W)


def test_mask_rcnn_needs_torch_or_local_weights(tmp_path):
    with pytest.raises(InputError):
        MaskRCNNSegmenter(tmp_path / "weights.pth", ["__background__", "cup"])
