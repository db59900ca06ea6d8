"""`bopask world CAPTURE --json` on realistic table-top captures: rooms with floors, walls and other
furniture, small / cluttered / wall-side tables, counters and shelves, trays, cameras looking down
20°–85°, rolled ±15°, 0.3–1.5 m above the table, seen through D435-, Azure-Kinect- and ZED-like sensor
models (noise, quantisation, holes, dark objects, flying pixels, range limits, smooth bias), written as
capture folders (depth.png at depth_scale 0.1 / 1.0, or depth.npy), with and without mask.png.

Truth is the camera pose each capture is rendered from. Every case must have an up-vector error
≤ 1° and a camera-height error ≤ 1.5 cm (the acceptance bound).
"""

from __future__ import annotations

import pytest

from helpers_sensors import AZURE_KINECT, D435_VGA, ZED
from helpers_world import MAX_HEIGHT_M, MAX_UP_DEG, Case, evaluate, format_table

pytestmark = pytest.mark.slow

CASES = [
    Case("small table, steep", "small_table", D435_VGA, 60, 0.7, roll_deg=8, seed=1),
    Case("small table, low 25°", "small_table", D435_VGA, 25, 0.4, roll_deg=-12, target=(0.05, 0.0, 0.0), seed=2),
    Case("small table, high 45°", "small_table", D435_VGA, 45, 1.2, roll_deg=5, azimuth_deg=30, seed=3),
    Case("small bare table, 35°", "small_table_bare", D435_VGA, 35, 1.0, roll_deg=-6, depth_file="npy", seed=4),
    Case("wall table, 30°", "wall_table", D435_VGA, 30, 0.45, roll_deg=15, seed=5),
    Case("wall table, 55°", "wall_table", AZURE_KINECT, 55, 0.8, roll_deg=-15, depth_file="png01", seed=6),
    Case("cluttered, 40°", "cluttered", D435_VGA, 40, 0.6, roll_deg=10, seed=7),
    Case("cluttered, 70°", "cluttered", ZED, 70, 0.9, roll_deg=-4, azimuth_deg=-20, depth_file="npy", seed=8),
    Case("counter edge, 35°", "counter", D435_VGA, 35, 0.5, roll_deg=-9, target=(0.0, -0.1, 0.0), seed=9),
    Case("shelf, 20°", "shelf", AZURE_KINECT, 20, 0.3, roll_deg=12, seed=10),
    Case("tray, 50°", "tray", D435_VGA, 50, 0.7, roll_deg=7, seed=11),
    Case("tray not in mask, 65°", "tray_unmasked", D435_VGA, 65, 0.6, roll_deg=-10, seed=12),
    Case("box lid, 45°", "box_lid", D435_VGA, 45, 0.55, roll_deg=14, depth_file="png01", seed=13),
    Case("coffee table, 40°", "coffee_table", AZURE_KINECT, 40, 1.1, roll_deg=-3, seed=14),
    Case("small table 25% of image", "small_table", D435_VGA, 50, 0.55, roll_deg=-7, seed=17),
    Case("small table 30%, 30°", "small_table", D435_VGA, 30, 0.35, roll_deg=11, azimuth_deg=15, seed=18),
    Case("floor clutter, 35°", "floor_clutter", D435_VGA, 35, 0.9, roll_deg=4, seed=19),
    Case("floor clutter, 60°, kinect", "floor_clutter", AZURE_KINECT, 60, 1.3, roll_deg=-13, seed=20),
    Case("top-down 85°", "cluttered", D435_VGA, 85, 1.0, roll_deg=15, seed=15),
    Case("top-down 80°, high", "small_table", AZURE_KINECT, 80, 1.5, roll_deg=-15, seed=16),
]

@pytest.mark.parametrize("with_mask", [False, True], ids=["nomask", "mask"])
@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_world_on_realistic_capture(case, with_mask, tmp_path):
    row = evaluate(case, tmp_path / "cap", with_mask)
    assert row["up_deg"] <= MAX_UP_DEG and abs(row["dh_m"]) <= MAX_HEIGHT_M, format_table([row])

