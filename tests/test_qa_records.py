"""`layout_records` on hand-built geometry (rearrangement with rendered masks) and `ask` on a capture
made from a synthetic frame."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from PIL import Image

from bopask.geometry import transform_points
from bopask.qa.config import GenerateConfig
from bopask.qa.records import layout_records
from bopask.render import render_scene
from bopask.scene import CaptureInputs
from helpers_qa import cluttered_layout


def test_rearrangement_record_of_a_boxed_in_target(schema_path: Path) -> None:
    from pycocotools import mask as cocomask

    lay = cluttered_layout()
    view = lay.views[0]
    meshes = [(transform_points(view.T_cam_from_world, o.vertices_world()), o.model.faces) for o in lay.objects]
    ids = render_scene(meshes, view.K, view.width, view.height).instance_id
    inst = np.where(ids >= 0, np.array([o.obj_id for o in lay.objects])[ids], 0)
    lay.capture = CaptureInputs("cluttered", Path("depth.png"), "file", inst, [], {}, {})
    cfg = GenerateConfig(types=("rearrangement", "pose"), max_rearrangement=2)
    recs = layout_records(None, lay, cfg)
    validator = jsonschema.Draft202012Validator(json.loads(schema_path.read_text()))
    for r in recs:
        validator.validate(r)
    rearr = [r for r in recs if r["type"] == "rearrangement"]
    assert [r["target"]["obj_id"] for r in rearr] == [1], "only the boxed-in target needs clearing"
    t = rearr[0]["target"]
    assert t["blockers"] and {b["obj_id"] for b in t["blockers"]} == {2, 3, 4, 5}
    for b in t["blockers"]:
        mask = cocomask.decode({"size": b["mask_rle"]["size"], "counts": b["mask_rle"]["counts"].encode()}) > 0
        assert np.array_equal(mask, inst == b["obj_id"])
        u, v = b["point_2d"]
        assert mask[int(v), int(u)]
    pts = json.loads(rearr[0]["answer"])["object markers"]
    assert pts == [[int(b["point_2d"][0]), int(b["point_2d"][1])] for b in t["blockers"]]
    assert rearr[0]["id"] == "capture/cluttered/000000/000000/rearrangement/0"


def make_capture(synth_root: Path, dest: Path) -> Path:
    """A capture folder (SPEC) from synthetic frame 0 of scene 0: rgb, depth, instance mask, labels."""
    src = synth_root / "test" / "000000"
    dest.mkdir(parents=True)
    cam = json.loads((src / "scene_camera.json").read_text())["0"]
    (dest / "camera.json").write_text(json.dumps({"cam_K": cam["cam_K"], "depth_scale": cam["depth_scale"]}))
    shutil.copy(src / "rgb" / "000000.png", dest / "rgb.png")
    shutil.copy(src / "depth" / "000000.png", dest / "depth.png")
    gt = json.loads((src / "scene_gt.json").read_text())["0"]
    names = json.loads((synth_root / "models" / "objects.json").read_text())
    m = None
    labels = {}
    for k, g in enumerate(gt):
        mk = np.array(Image.open(src / "mask_visib" / f"000000_{k:06d}.png")) > 0
        m = np.zeros(mk.shape, np.uint8) if m is None else m
        m[mk & (m == 0)] = k + 1
        labels[str(k + 1)] = names[str(g["obj_id"])]["long"]
    Image.fromarray(m).save(dest / "mask.png")
    (dest / "labels.json").write_text(json.dumps(labels))
    return dest


@pytest.mark.slow
def test_ask_on_a_capture(synth_root: Path, tmp_path: Path, schema_path: Path) -> None:
    cap = make_capture(synth_root, tmp_path / "my_capture")
    res = subprocess.run([sys.executable, "-m", "bopask.cli", "ask", str(cap), "--out", str(tmp_path / "o"), "--json"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    recs = json.loads(res.stdout)["records"]
    validator = jsonschema.Draft202012Validator(json.loads(schema_path.read_text()))
    for r in recs:
        validator.validate(r)
    types = {r["type"] for r in recs}
    assert {"pose", "grasp", "spatial", "depth"} <= types, types
    labels = json.loads((cap / "labels.json").read_text())
    for r in recs:
        if r["type"] == "pose":
            text = labels[str(r["target"]["obj_id"])]
            assert text.split(" ", 1)[1] in r["question"]  # named from labels.json (article dropped)
    assert (tmp_path / "o" / recs[0]["image"]).is_file()
    bad = subprocess.run([sys.executable, "-m", "bopask.cli", "ask", str(tmp_path / "nope")], capture_output=True,
                         text=True, timeout=120)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1


@pytest.mark.slow
def test_ask_out_files_are_written_atomically(synth_root: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every file `ask` writes under OUT arrives by an atomic rename of a complete temporary file (an
    interrupted run leaves no half-written file), and none of the temporaries is left behind."""
    import os

    import bopask.io.atomic as atomic
    from bopask.qa.ask import AskConfig, ask

    cap = make_capture(synth_root, tmp_path / "cap")
    out = tmp_path / "o"
    renamed: list[Path] = []

    def replace(src: str | Path, dst: str | Path) -> None:
        renamed.append(Path(dst))
        os.rename(src, dst)

    monkeypatch.setattr(atomic.os, "replace", replace)
    recs = ask(AskConfig(cap, out, GenerateConfig(dataset_name="capture", types=("pose", "depth"), progress=False)))
    written = sorted(p for p in out.rglob("*") if p.is_file())
    assert written == sorted(p for p in renamed if out in p.parents) and len(written) == 6 + 1 + 1  # qa/*.jsonl, the image, manifest.json
    assert (out / recs[0]["image"]).read_bytes() == (cap / "rgb.png").read_bytes()
    assert [json.loads(x) for x in (out / "qa" / "pose.jsonl").read_text().splitlines()] == \
        [r for r in recs if r["type"] == "pose"]
