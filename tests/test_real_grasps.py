"""Grasps on real captures (../shared/data/real) against independent truths (tests/helpers_real.py): which
objects an 80 mm gripper can hold (`holdable`: the eroded mask core's narrowest side, depth on its interior,
and not walled in: a brute-force sweep of a box model of the Franka hand finds a straddling pose clear of the
table and of the neighbours' measured points, `blocked_by_neighbours`)
and the contact test of a grasp (`contact_ok`), counted once (`grasp_records`) for these tests and for
bench/bench_real.py. Issue 14's targets per source: every holdable object gets >= 1 grasp, >= 90% of the
top-5 grasps pass; where the code does not reach one yet the test is a strict xfail naming what remains."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from bopask.geometry import invert_T, transform_points
from bopask.grasp.run import GraspsConfig, grasps
from bopask.io.capture import load_capture
from bopask.world.capture import capture_world
from helpers_real import MAX_OPENING_M, core_world, erosion_px, frames, grasp_records, holdable, min_area_rect

pytestmark = pytest.mark.slow

MASKED = ("sixdof_graspnet_demo", "gqcnn_primesense", "graspnet1b_kinect")
# Measured now (holdable objects without a grasp, and why): the strict xfails below name them.
MISSING = {"gqcnn_primesense": "single_object_1 (T clip): hole-filled depth smears it over its concavities (the "
                               "prism keeps its hull there) and rounds its stem's sides (no pair in the friction "
                               "cone); its 8-10 mm bar is too low for walls 6 mm below the top",
           "graspnet1b_kinect": "3 of 7 without a grasp: banana 6 (flattened depth: hidden walls only 5-9 mm up, no "
                                "pair the fingers pass by 4 mm with the tips 2 mm over the table), lying bottle 62 (its "
                                "from-above candidates end < 0.5 mm under the 2 mm table clearance; closed above it, "
                                "their far contacts are on the prism wall the depth veil puts 1.4 cm past its far "
                                "side), block 27 (no antipodal pair on its revolution, nor on its prism); bottle 39 is "
                                "not holdable there (blocked_by_neighbours: every straddling pose of the box hand meets "
                                "measured points of the box, the can or the unmasked depth beside the box; neither "
                                "alone)"}
FAILING_TOP5: dict[str, str] = {}


def _records(real_root, folder):
    cap = load_capture(folder)
    T_wc = np.asarray(capture_world(cap).T_world_from_cam)
    T_cw = invert_T(T_wc)
    n_tab = T_cw[:3, 2]
    res = grasps(GraspsConfig(folder, top=5))
    return cap, T_wc, grasp_records(cap, T_wc, n_tab, -float(n_tab @ T_cw[:3, 3]), res["objects"]), res


@pytest.fixture(scope="module")
def per_source(real_root):
    """source → list of `grasp_records` rows (with the capture's name) over its masked captures."""
    out: dict[str, list[dict]] = {}
    for source, folder in frames(real_root):
        if source in MASKED:
            _, _, rec, _ = _records(real_root, folder)
            out.setdefault(source, []).extend({**r, "capture": folder.name} for r in rec)
    return out


def _xfail_unless_met(request, table: dict, source: str) -> None:
    if source in table:
        request.applymarker(pytest.mark.xfail(strict=True, reason=table[source]))


@pytest.mark.parametrize("source", MASKED)
def test_every_holdable_object_gets_a_grasp(per_source, source, request):
    _xfail_unless_met(request, MISSING, source)
    rows = [r for r in per_source[source] if r["holdable"]]
    assert rows, f"no holdable object in {source}"
    missing = [(r["capture"], r["id"], round(r["narrowest_m"], 3), r["reason"]) for r in rows if r["grasps"] == 0]
    assert not missing, missing


@pytest.mark.parametrize("source", MASKED)
def test_top5_contacts_pass(per_source, source, request):
    _xfail_unless_met(request, FAILING_TOP5, source)
    ok = [p for r in per_source[source] for p in r["passing"]]
    assert ok, f"no grasp in {source}"
    assert np.mean(ok) >= 0.9, (sum(ok), len(ok), [(r["capture"], r["id"], r["passing"]) for r in per_source[source]
                                                    if not all(r["passing"])])


def test_objects_without_a_grasp_say_why(per_source):
    """Every masked object left without a grasp carries a one-line reason."""
    rows = [r for rs in per_source.values() for r in rs if r["grasps"] == 0]
    assert all(isinstance(r["reason"], str) and r["reason"] and "\n" not in r["reason"] for r in rows), rows


def test_graspnet1b_box_best_grasp_closes_across_its_narrow_side(real_root):
    """GraspNet-1Billion's box (id 1): the best grasp closes horizontally across the box's narrow side
    (between the eroded core's narrow side and that plus the erosion on both sides), its contacts just outside the
    core's footprint (on the walls, within 1 cm in plan) and below its top; all of the top 5 pass."""
    cap, T_wc, rec, res = _records(real_root, real_root / "graspnet1b_kinect" / "example_0000")
    m = cap.instance_mask == 1
    got = {o["id"]: o for o in res["objects"]}[1]["grasps"]
    core_w = core_world(m, cap.depth_m, cap.K, T_wc)
    size, _ = min_area_rect(core_w[:, :2])
    z_med = float(np.median(cap.depth_m[m & (cap.depth_m > 0)]))
    erosion_m = erosion_px(z_med, cap.K[0, 0]) * z_med / cap.K[0, 0]
    assert got and size[0] <= MAX_OPENING_M
    c_w = transform_points(T_wc, np.asarray(got[0]["contacts_cam"]))
    axis = (c_w[1] - c_w[0]) / np.linalg.norm(c_w[1] - c_w[0])
    assert abs(axis[2]) < np.sin(np.deg2rad(10))
    # The box's width lies between its eroded core's narrow side and that plus the erosion on both sides.
    assert size[0] - 0.003 <= np.linalg.norm(c_w[1] - c_w[0]) <= size[0] + 2 * erosion_m + 0.005
    assert np.all(cKDTree(core_w[:, :2]).query(c_w[:, :2])[0] < 0.01)
    assert np.all(c_w[:, 2] < core_w[:, 2].max())
    assert all({r["id"]: r for r in rec}[1]["passing"])


def _top_down_scene(walls: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Depth (H, W) [m] of a camera 0.5 m straight above a table, K, T_world_from_cam and the mask of a 4 cm
    cube at the centre; with walls, 10 cm high blocks stand 1 cm from each of its sides."""
    K = np.array([[600.0, 0, 200], [0, 600.0, 200], [0, 0, 1]])
    T_wc = np.array([[1.0, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 0.5], [0, 0, 0, 1]])
    depth = np.full((400, 400), 0.5)
    px = lambda x_m, z_m: int(round(200 + 600 * x_m / z_m))  # noqa: E731
    c = slice(px(-0.02, 0.46), px(0.02, 0.46))
    if walls:
        o, i = px(-0.08, 0.4), px(-0.03, 0.4)
        depth[o:400 - o, o:400 - o] = 0.4
        depth[i:400 - i, i:400 - i] = 0.5
    depth[c, c] = 0.46
    mask = np.zeros(depth.shape, bool)
    mask[c, c] = True
    return depth, K, T_wc, mask


@pytest.mark.parametrize("walls", [False, True])
def test_holdable_leaves_out_an_object_its_neighbours_wall_in(walls):
    """The truth's reach check (`helpers_real.blocked_by_neighbours`) on a rendered top view: a 4 cm cube alone is
    holdable; walled in 1 cm away by 10 cm high blocks (thinner gaps than a finger, taller than the fingers
    reach), no hand pose straddles it clear of them."""
    depth, K, T_wc, mask = _top_down_scene(walls)
    can, narrow = holdable(mask, depth, K, T_wc, ~mask)
    assert 0.02 < narrow <= 0.04  # the eroded core of the 4 cm face
    assert can is not walls
