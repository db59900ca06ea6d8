"""The reader on BOP's other layouts: multi-sensor scenes (`scene_camera_{sensor}.json`, `rgb_{sensor}/`, ...)
and gray images, built here from a synthetic tree."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from bopask.io.bop import BopDataset, FrameMiss, FrameSelection
from bopask.synth import SynthConfig, synth
from helpers_cli import BOPASK

STEMS_JSON = ("scene_camera", "scene_gt", "scene_gt_info")
STEMS_DIR = ("rgb", "depth", "mask", "mask_visib")


@pytest.fixture(scope="module")
def classic(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return synth(SynthConfig(out=tmp_path_factory.mktemp("cl") / "c", scenes=1, frames=2, objects=3, seed=6,
                             width=96, height=72))


def _to_gray(src: Path, dst: Path) -> None:
    dst.mkdir(parents=True)
    for p in sorted(src.glob("*.png")):
        Image.open(p).convert("L").save(dst / p.name)


@pytest.fixture(scope="module")
def multi(classic: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Scene 0 as two sensors: `cam1` (rgb_cam1/, ...) and `cam2` whose images are gray (gray_cam2/)."""
    root = tmp_path_factory.mktemp("ms") / "m"
    shutil.copytree(classic / "models", root / "models")
    src, dst = classic / "test" / "000000", root / "test" / "000000"
    dst.mkdir(parents=True)
    for sensor in ("cam1", "cam2"):
        for stem in STEMS_JSON:
            shutil.copy(src / f"{stem}.json", dst / f"{stem}_{sensor}.json")
        for stem in STEMS_DIR:
            if sensor == "cam2" and stem == "rgb":
                _to_gray(src / "rgb", dst / "gray_cam2")
            else:
                shutil.copytree(src / stem, dst / f"{stem}_{sensor}")
    return root


def test_multi_sensor_scene_reads_per_sensor(classic: Path, multi: Path) -> None:
    ref = BopDataset(classic).scene("test", 0)
    ds = BopDataset(multi)
    assert ds.splits() == ["test"] and ds.sensors("test") == ["cam1", "cam2"]
    assert ds.scene("test", 0).sensor == "cam1"  # the first sensor when none is asked for
    for sensor in ("cam1", "cam2"):
        sc = ds.scene("test", 0, sensor)
        assert sc.im_ids == ref.im_ids == [0, 1]
        for fr, fr_ref in zip(sc.frames(), ref.frames(), strict=True):
            assert fr.sensor == sensor and (fr.scene_id, fr.im_id) == (fr_ref.scene_id, fr_ref.im_id)
            assert fr.rgb_path.parent.name == ("rgb_cam1" if sensor == "cam1" else "gray_cam2")
            assert fr.depth_path.parent.name == f"depth_{sensor}"
            assert np.array_equal(fr.camera.K, fr_ref.camera.K)
            assert np.allclose(fr.camera.T_cam_from_world, fr_ref.camera.T_cam_from_world)
            assert np.array_equal(fr.depth_m(), fr_ref.depth_m())
            for a, b in zip(fr.instances, fr_ref.instances, strict=True):
                assert a.obj_id == b.obj_id and a.gt_info == b.gt_info
                assert np.array_equal(fr.mask(a.gt_idx), fr_ref.mask(b.gt_idx))
                assert fr.mask_path(a.gt_idx).parent.name == f"mask_visib_{sensor}"
            if sensor == "cam1":
                assert np.array_equal(fr.rgb(), fr_ref.rgb())
            else:
                gray = np.asarray(Image.open(fr_ref.rgb_path).convert("L"))
                assert np.array_equal(fr.rgb(), np.repeat(gray[..., None], 3, axis=2))


def test_select_gives_the_frames_and_typed_misses(classic: Path, multi: Path) -> None:
    """A run's frames per scene and sensor: those asked for that the scene has, in scene order, and a miss
    per one it lacks; the sensors are those whose camera file the scene holds."""
    ds = BopDataset(multi)
    assert ds.scene_sensors("test", 0, ["cam2", "cam9"]) == ["cam2"]
    assert BopDataset(classic).scene_sensors("test", 0, [None]) == [None]
    sel = ds.select("test", 0, "cam2", [7, 1, 0])
    assert sel == FrameSelection(0, "cam2", [0, 1], [FrameMiss(0, "cam2", 7, "not in the scene")])
    assert ds.select("test", 0, "cam1").im_ids == [0, 1] and not ds.select("test", 0, "cam1").misses


def test_info_lists_each_sensor(multi: Path) -> None:
    p = subprocess.run([*BOPASK, "info", str(multi), "--json"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    rows = json.loads(p.stdout)["splits"]
    assert [(r["sensor"], r["frames"], r["instances"], r["frames_with_masks_visib"]) for r in rows] == [
        ("cam1", 2, 6, 2), ("cam2", 2, 6, 2)]
    assert all(r["missing"] == [] for r in rows)


def test_classic_scene_with_gray_images(classic: Path, tmp_path: Path) -> None:
    root = tmp_path / "g"
    shutil.copytree(classic, root)
    sc_dir = root / "test" / "000000"
    shutil.rmtree(sc_dir / "rgb")
    _to_gray(classic / "test" / "000000" / "rgb", sc_dir / "gray")
    fr = BopDataset(root).scene("test", 0).frame(1)
    rgb = fr.rgb()
    assert fr.rgb_path.parent.name == "gray" and rgb.shape == (72, 96, 3) and rgb.dtype == np.uint8
    assert np.array_equal(rgb[..., 0], rgb[..., 2]) and len(np.unique(rgb)) > 10
