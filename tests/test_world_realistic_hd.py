"""The realistic-capture suite of test_world_realistic at 1280×720 (D435 HD, ZED): accuracy, and the
installed `bopask world CAPTURE --json` command end to end. Its speed is bench/bench_world.py's."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from helpers_cli import BOPASK
from helpers_sensors import D435_HD, ZED
from helpers_world import MAX_HEIGHT_M, MAX_UP_DEG, Case, evaluate, format_table, render_capture

pytestmark = pytest.mark.slow

CASES = [
    Case("HD small table 25%", "small_table", D435_HD, 45, 0.5, roll_deg=9, seed=31),
    Case("HD cluttered 60°", "cluttered", D435_HD, 60, 0.8, roll_deg=12, depth_file="png01", seed=32),
    Case("HD counter 35°", "counter", ZED, 35, 0.5, roll_deg=-8, depth_file="npy", seed=33),
    Case("HD wall table 25°", "wall_table", D435_HD, 25, 0.35, roll_deg=-15, seed=34),
    Case("HD tray 75°", "tray_unmasked", ZED, 75, 1.2, roll_deg=3, seed=35),
    Case("HD shelf 30°", "shelf", D435_HD, 30, 0.4, roll_deg=6, seed=36),
]

@pytest.mark.parametrize("with_mask", [False, True], ids=["nomask", "mask"])
@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_world_on_hd_capture(case, with_mask, tmp_path):
    row = evaluate(case, tmp_path / "cap", with_mask)
    assert row["up_deg"] <= MAX_UP_DEG and abs(row["dh_m"]) <= MAX_HEIGHT_M, format_table([row])


def test_world_command_json_on_a_capture(tmp_path):
    """The installed CLI prints exactly one JSON object with SPEC's keys and the true world."""
    folder = tmp_path / "cap"
    T_wc, _ = render_capture(CASES[1], folder, with_mask=False)
    res = subprocess.run([*BOPASK, "world", str(folder), "--json"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    js = json.loads(res.stdout)
    assert {"T_world_from_cam", "table_normal_cam", "camera_height_m", "inliers"} <= set(js)
    up = np.degrees(np.arccos(np.clip(np.asarray(js["table_normal_cam"]) @ T_wc[2, :3], -1, 1)))
    assert up <= MAX_UP_DEG and abs(js["camera_height_m"] - T_wc[2, 3]) <= MAX_HEIGHT_M
    assert js["inliers"] > 10000

