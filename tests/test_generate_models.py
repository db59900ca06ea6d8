"""An object the frames show without a model is bad input for `generate` (exit 2 naming the file) unless
`--skip-missing-models`: then it is left out of every question and the manifest lists it."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

FAST = ("--scenes", "0", "--types", "pose,spatial", "--no-progress")


def _run(*args: object) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "bopask.cli", "generate", *map(str, args)],
                          capture_output=True, text=True, timeout=300)


def _shown(root: Path) -> list[int]:
    gts = json.loads((root / "test" / "000000" / "scene_gt.json").read_text())
    return sorted({g["obj_id"] for v in gts.values() for g in v})


@pytest.fixture
def tree_without_one_mesh(synth_root: Path, tmp_path: Path) -> tuple[Path, int]:
    """synth_root with the mesh file of the first object scene 0 shows removed (everything else linked)."""
    root = tmp_path / "ds"
    (root / "models").mkdir(parents=True)
    lost = _shown(synth_root)[0]
    for f in (synth_root / "models").iterdir():
        if f.name != f"obj_{lost:06d}.ply":
            (root / "models" / f.name).symlink_to(f)
    (root / "test").symlink_to(synth_root / "test")
    return root, lost


def test_missing_mesh_exits_2_naming_it(tree_without_one_mesh: tuple[Path, int], tmp_path: Path) -> None:
    root, lost = tree_without_one_mesh
    r = _run(root, "--out", tmp_path / "out", *FAST)
    assert r.returncode == 2, r.stderr[-2000:]
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert str(root / "models" / f"obj_{lost:06d}.ply") in r.stderr and "--skip-missing-models" in r.stderr
    assert not (tmp_path / "out").exists()


def test_skip_missing_models_lists_the_dropped_object(tree_without_one_mesh: tuple[Path, int],
                                                      tmp_path: Path) -> None:
    root, lost = tree_without_one_mesh
    out = tmp_path / "out"
    r = _run(root, "--out", out, "--skip-missing-models", *FAST)
    assert r.returncode == 0, r.stderr[-2000:]
    assert f"objects {lost} " in r.stderr
    m = json.loads((out / "manifest.json").read_text())
    frames = len(json.loads((root / "test" / "000000" / "scene_gt.json").read_text()))
    assert m["skipped"]["objects"] == [{"obj_id": lost, "reason": f"no mesh file obj_{lost:06d}.ply in models/",
                                        "frames": frames}]
    assert m["config"]["skip_missing_models"] is True
    recs = [json.loads(x) for f in sorted((out / "qa").glob("*.jsonl")) for x in f.read_text().splitlines()]
    asked = {r_["target"]["obj_id"] for r_ in recs if r_["type"] == "pose"}
    assert recs and lost not in asked and asked <= set(_shown(root))


@pytest.mark.slow
def test_object_missing_from_models_info(synth_root: Path, tmp_path: Path) -> None:
    """An obj_id that models_info.json does not list: exit 2 naming that file; skipped with the option."""
    root = tmp_path / "ds"
    shutil.copytree(synth_root / "test" / "000000", root / "test" / "000000")
    (root / "models").symlink_to(synth_root / "models")
    gt_path = root / "test" / "000000" / "scene_gt.json"
    gt = json.loads(gt_path.read_text())
    gt["0"][0]["obj_id"] = 99
    gt_path.write_text(json.dumps(gt))
    r = _run(root, "--out", tmp_path / "out", *FAST)
    assert r.returncode == 2 and str(root / "models" / "models_info.json") in r.stderr and "object 99" in r.stderr
    r = _run(root, "--out", tmp_path / "out", "--skip-missing-models", *FAST)
    assert r.returncode == 0, r.stderr[-2000:]
    m = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert m["skipped"]["objects"] == [{"obj_id": 99, "reason": "no entry in models/models_info.json", "frames": 1}]
