"""World frames and paths on real captures (../shared/data/real) against independent truths
(tests/helpers_real.py): the table plane of a hand-checked table region where one is drawn (ucn_demo, no
masks), else a seeded RANSAC + Tukey refit of the table pixels near the estimate with the masks' objects left
out; the objects' centres from GraspNet-1Billion's 6D poses. And the same world, byte for byte, in two
processes with different thread counts."""

from __future__ import annotations

import json
import os
import subprocess

import numpy as np
import pytest

from bopask.geometry import transform_points
from bopask.io.capture import load_capture
from bopask.world.capture import capture_world
from helpers_cli import BOPASK
from helpers_real import frames, world_error

pytestmark = pytest.mark.slow

MAX_UP_DEG = 0.5
MAX_HEIGHT_M = 0.01
MAX_END_M = 0.02
SOURCES = ("cleargrasp_real_d435", "gqcnn_primesense", "graspnet1b_kinect", "sixdof_graspnet_demo", "ucn_demo")


@pytest.mark.parametrize("source", SOURCES)
def test_world_up_and_height_on_real_captures(real_root, source):
    """Every capture's estimated up vector within 0.5° and camera height within 1 cm of the table's
    (measured worst: 0.40° and 3 mm, ucn_demo/000006, against its hand-checked region)."""
    rows = []
    for src, folder in frames(real_root):
        if src == source:
            cap = load_capture(folder)
            rows.append((folder.name, *world_error(folder, cap, capture_world(cap).T_world_from_cam)[:3]))
    assert rows
    assert max(r[1] for r in rows) <= MAX_UP_DEG, rows
    assert max(r[2] for r in rows) <= MAX_HEIGHT_M, rows


def test_world_is_the_same_bytes_in_two_processes(real_root):
    """`bopask world --json` on a capture without mask (segmentation, plane search, refinement) prints the
    same bytes in two processes, one with one OpenMP/BLAS thread and one with two."""
    folder = real_root / "ucn_demo" / "000006"
    outs = []
    for threads in ("1", "2"):
        env = os.environ | {"OMP_NUM_THREADS": threads, "OPENBLAS_NUM_THREADS": threads, "MKL_NUM_THREADS": threads}
        run = subprocess.run([*BOPASK, "world", str(folder), "--json"], capture_output=True, env=env, timeout=600)
        assert run.returncode == 0, run.stderr.decode()[-2000:]
        outs.append(run.stdout)
    assert outs[0] == outs[1]
    assert json.loads(outs[0])["camera_height_m"] > 0


def test_path_ends_over_the_objects_centres(real_root):
    """`plan` between GraspNet-1Billion's objects (each to the next, in a ring): both ends of every path lie
    within 2 cm (horizontally) of the objects' centres from their 6D poses (measured worst 1.3 cm)."""
    from bopask.plan.run import PlanCommandConfig, plan_command

    folder = real_root / "graspnet1b_kinect" / "example_0000"
    centres = {o["id"]: np.asarray(o["t"]) for o in json.loads((folder / "gt.json").read_text())["objects"]}
    ids = sorted(centres)
    worst = []
    for k, i in enumerate(ids):
        j = ids[(k + 1) % len(ids)]
        res = plan_command(PlanCommandConfig(folder, from_id=i, to_id=j))
        assert res["found"], (i, j)
        path, T_wc = np.asarray(res["path_world"]), np.asarray(res["T_world_from_cam"])
        for end, oid in ((path[0], i), (path[-1], j)):
            c = transform_points(T_wc, centres[oid][None])[0]
            worst.append((float(np.linalg.norm(end[:2] - c[:2])), oid))
    assert max(worst)[0] <= MAX_END_M, sorted(worst)[-3:]


def test_ask_without_mask_asks_every_type_the_facts_allow(real_root, tmp_path):
    """`ask` on the GraspNet frame with mask.png hidden: pose, grasp, trajectory (among the few objects that
    can be picked), spatial and depth questions, naming objects by what the image shows, never by number.
    Each grasp question's object is one of GraspNet-1Billion's (its 6D pose's origin, projected, lies inside
    the segmented instance the record names: not a patch of table or a shadow), and its points lie inside
    the image (measured: 3 grasp questions, on the toy elephant, the cup and the Cheez-It box)."""
    from bopask.geometry import project
    from bopask.qa.ask import AskConfig, ask
    from bopask.world.unmasked import segment_capture
    from helpers_real import hidden_copy

    folder = real_root / "graspnet1b_kinect" / "example_0000"
    cap = hidden_copy(folder, tmp_path / "cap")
    recs = ask(AskConfig(cap))
    assert {r["type"] for r in recs} >= {"pose", "grasp", "trajectory", "spatial", "depth"}
    assert all("object 1" not in r["question"] and "number" not in r["question"] for r in recs)
    ids = segment_capture(load_capture(cap)).instance_mask
    K = np.asarray(json.loads((folder / "camera.json").read_text())["cam_K"], float).reshape(3, 3)
    origins = np.rint(project(np.array([o["t"] for o in json.loads((folder / "gt.json").read_text())["objects"]]),
                              K)).astype(int)
    holds_gt = {int(ids[v, u]) for u, v in origins if 0 <= v < ids.shape[0] and 0 <= u < ids.shape[1]} - {0}
    grasps = [r for r in recs if r["type"] == "grasp"]
    assert grasps and all(r["target"]["obj_id"] in holds_gt for r in grasps), (holds_gt, grasps)
    for r in grasps:
        uv = np.array(list(r["target"]["points_2d"].values()))
        assert np.all((uv >= 0) & (uv < [ids.shape[1], ids.shape[0]]))
