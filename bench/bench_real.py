"""Real RGB-D captures (../shared/data/real: RealSense, PrimeSense, Azure Kinect; README there): per source,
the figures a robot relies on, beside those of the code before issue 14 (main@86fbe5c, run from a
temporary `git worktree` when git can make one).

- grasps (counted by tests/helpers_real.grasp_records, as tests/test_real_grasps.py counts them): objects
  with ≥ 1 grasp / objects an 80 mm gripper can hold (`holdable`: narrowest side of the eroded mask core's
  footprint ≤ 75 mm, depth on its interior); share of the top-5 grasps whose two contacts are on the
  object (within a few pixels' footprint plus the erosion band of its eroded-core cloud, or hidden behind
  that core's surface inside the mask) with the measured normal there within 35° of the closing axis;
  transparent objects (ClearGrasp, the union mask split into its parts) flagged and not grasped;
- clouds: worst and median |extent − core extent| (core points on the table left out) of the object clouds (min-area box on the table, height);
- world: up-vector error [deg] and camera-height error [mm] against the table plane: of a hand-checked table
  region (tests/data/real_table_regions.json: ucn_demo, which has no masks), else a careful refit (seeded
  RANSAC at 2.5 σ of the sensor's noise at that range on the table pixels, then Tukey IRLS; ClearGrasp on
  its opaque ground-truth depth);
- plan: horizontal distance of the path ends to the objects' centres (GraspNet-1Billion's 6D poses);
- segment: mask-free segmentation run with mask.png hidden: instances of mask.png found with mask IoU ≥ 0.5
  (best-overlapping segment), and the CPU seconds of one segmentation (plane fit included); on captures
  without any mask, the objects annotated by hand (tests/data/real_table_objects.json: one pixel in each)
  that an instance holds alone.

Truths never use the code under test, except the world frame that turns the GT centres horizontal and the
2 cm band that picks the table pixels for the careful refit where no hand-checked region is drawn.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from tests.helpers_real import (
    MIN_CORE_PX,
    annotated_alone,
    best_iou,
    core_mask,
    core_world,
    extents,
    frames,
    grasp_records,
    masked_instances,
    min_area_rect,
    transparent_capture,
    world_error,
)

REPO = Path(__file__).resolve().parents[1]
# ../shared beside the clone, or beside a folder of worktrees (wt/<name>/)
REAL = next((p / "shared" for p in REPO.parents if (p / "shared" / "data").is_dir()), REPO.parent / "shared") / "data" / "real"
BEFORE = "86fbe5c"


def measure(root: Path = REAL) -> dict:
    """Figures per source (dict of dicts, JSON-able) of the code on the path (see the module docstring)."""
    from bopask.errors import BopaskError
    from bopask.geometry import transform_points
    from bopask.io.capture import load_capture

    try:
        from bopask.grasp.run import GraspsConfig, grasps
        from bopask.plan.run import PlanCommandConfig, plan_command
    except ImportError:  # the code before the commands' cores moved beside their domains (main@BEFORE)
        from bopask.commands.grasps import GraspsConfig, grasps
        from bopask.commands.plan import PlanCommandConfig, plan_command
    from bopask.world.capture import capture_layout

    try:
        from bopask.world.unmasked import segment_capture
    except ImportError:  # the code before issue 14 had no mask-free segmentation
        segment_capture = None

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    acc: dict[str, dict[str, list]] = {}
    tmp = Path(tempfile.mkdtemp(prefix="bench_real_"))
    for source, folder in frames(root):
        a = acc.setdefault(source, {k: [] for k in ("up_deg", "height_mm", "graspable", "grasped", "contacts",
                                                     "ext_err_m", "plan_m", "transparent", "errors", "truth",
                                                     "seg_iou", "seg_cpu_s", "seg_annotated")})
        cap = load_capture(folder)
        try:
            layout = capture_layout(cap)
        except BopaskError as e:
            a["errors"].append(f"{folder.name}: {e}")
            continue
        T_wc = np.asarray(layout.views[0].T_world_from_cam)
        up_deg, height_m, how, _ = world_error(folder, cap, T_wc)
        a["up_deg"].append(up_deg)
        a["height_mm"].append(1e3 * height_m)
        a["truth"].append(how)
        inst = masked_instances(cap)
        if cap.instance_mask is None and segment_capture is not None and layout.capture is not None:
            seg_ids = layout.capture.instance_mask
            alone = annotated_alone(f"{source}/{folder.name}", np.zeros(cap.depth_m.shape, int) if seg_ids is None
                                    else seg_ids)
            a["seg_annotated"] += [] if alone is None else [int(v) for v in alone.values()]
        if inst and segment_capture is not None:
            t0 = time.process_time()
            seg = segment_capture(replace(cap, instance_mask=None)).instance_mask
            a["seg_cpu_s"].append(time.process_time() - t0)
            a["seg_iou"] += [best_iou(m, seg) for _, m in inst]
        if inst:
            res = grasps(GraspsConfig(folder, top=5))
            # The grasp figures take the table from the world frame under test, as the test does (one count).
            for r in grasp_records(cap, T_wc, T_wc[2, :3], float(T_wc[2, 3]), res["objects"]):
                a["graspable"].append(int(r["holdable"]))
                a["grasped"].append(int(r["holdable"] and r["grasps"] > 0))
                a["contacts"] += [int(p) for p in r["passing"]]
            for iid, m in inst:
                if core_mask(m, cap.depth_m, cap.K[0, 0]).sum() < MIN_CORE_PX:
                    continue
                core_w = core_world(m, cap.depth_m, cap.K, T_wc)
                _, axes = min_area_rect(core_w[:, :2])
                obj = next((o for o in layout.objects if o.obj_id == iid), None)
                if obj is not None:
                    a["ext_err_m"].append(float(np.abs(extents(obj.points_world, axes) - extents(core_w, axes)).max()))
            gt = folder / "gt.json"
            if gt.is_file():
                centres = {o["id"]: np.asarray(o["t"]) for o in json.loads(gt.read_text())["objects"]}
                ids = [o.obj_id for o in layout.objects if o.obj_id in centres]
                for k, i in enumerate(ids):
                    j = ids[(k + 1) % len(ids)]
                    res = plan_command(PlanCommandConfig(folder, from_id=i, to_id=j))
                    if not res.get("found"):
                        a["plan_m"].append(float("inf"))
                        continue
                    p = np.asarray(res["path_world"])
                    T = np.asarray(res["T_world_from_cam"])
                    for end, oid in ((p[0], i), (p[-1], j)):
                        c = transform_points(T, centres[oid][None])[0]
                        a["plan_m"].append(float(np.linalg.norm(end[:2] - c[:2])))
        tcap = transparent_capture(folder, tmp)
        if tcap is not None:
            res = grasps(GraspsConfig(tcap, top=5))
            for o in res["objects"]:
                a["transparent"].append(int(bool(o.get("flagged")) and not o["grasps"]))
            a["transparent"] += [1] * len(res.get("objects_without_depth", []))  # named as without depth
    return acc


def summary(acc: dict) -> dict[str, dict[str, str]]:
    """Printable figures per source from `measure`'s lists."""
    out = {}
    for s, a in acc.items():
        r = {"world up [deg] max/med": f"{max(a['up_deg']):.2f} / {np.median(a['up_deg']):.2f}" if a["up_deg"] else "-",
             "height [mm] max/med": f"{max(a['height_mm']):.1f} / {np.median(a['height_mm']):.1f}"
             if a["height_mm"] else "-",
             "grasped/graspable": f"{sum(a['grasped'])}/{sum(a['graspable'])}" if a["graspable"] else "-",
             "top-5 pass": f"{100 * np.mean(a['contacts']):.0f}% of {len(a['contacts'])}" if a["contacts"] else "-",
             "extent err [cm] max/med": f"{100 * max(a['ext_err_m']):.1f} / {100 * np.median(a['ext_err_m']):.1f}"
             if a["ext_err_m"] else "-",
             "plan end [cm] max/med": f"{100 * max(a['plan_m']):.1f} / {100 * np.median(a['plan_m']):.1f}"
             if a["plan_m"] else "-",
             "transparent flagged": f"{sum(a['transparent'])}/{len(a['transparent'])}" if a["transparent"] else "-",
             "mask-free IoU>=0.5": f"{sum(np.asarray(a.get('seg_iou', [])) >= 0.5)}/{len(a['seg_iou'])}"
             if a.get("seg_iou") else "-",
             "mask-free, hand-annotated": f"{sum(a['seg_annotated'])}/{len(a['seg_annotated'])} found alone"
             if a.get("seg_annotated") else "-",
             "segment CPU [s] max/med": f"{max(a['seg_cpu_s']):.1f} / {np.median(a['seg_cpu_s']):.1f}"
             if a.get("seg_cpu_s") else "-",
             "world truth": ", ".join(f"{a['truth'].count(k)} {k}" for k in sorted(set(a["truth"])))
             if a.get("truth") else "-"}
        if a["errors"]:
            r["errors"] = "; ".join(a["errors"])
        out[s] = r
    return out


def measure_before(root: Path = REAL) -> dict | None:
    """`measure` run on the code of main@BEFORE from a temporary git worktree (None when git cannot make one)."""
    with tempfile.TemporaryDirectory() as tmp:
        wt = Path(tmp) / "before"
        made = subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(wt), BEFORE],
                              capture_output=True, text=True)
        if made.returncode != 0:
            print(f"(no before figures: git worktree failed: {made.stderr.strip()})")
            return None
        try:
            code = (f"import json,sys; sys.path.insert(0, {str(REPO)!r}); from bench.bench_real import measure; "
                    f"print(json.dumps(measure()))")
            env = os.environ | {"PYTHONPATH": str(wt / "src"), "OMP_NUM_THREADS": "1"}
            run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
            if run.returncode != 0:
                print(f"(no before figures: {run.stderr.strip().splitlines()[-1:]})")
                return None
            return json.loads(run.stdout.strip().splitlines()[-1])
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(wt)], capture_output=True)


def main() -> None:
    if not REAL.is_dir():
        print(f"no real captures at {REAL}")
        return
    before = measure_before()
    now = summary(measure())
    old = summary(before) if before else {}
    for s in sorted(now):
        print(f"-- {s}")
        for k, v in now[s].items():
            was = old.get(s, {}).get(k, "-")
            print(f"   {k:26s} now {v:24s} before {was}")


if __name__ == "__main__":
    main()
