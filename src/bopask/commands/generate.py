"""`bopask generate BOP_ROOT --split SPLIT [--scenes IDS] [--frames IDS] --out OUT`: the QA dataset."""

from __future__ import annotations

from typing import Any

from bopask.app import app, config_command
from bopask.sim.run_config import VerifiedGenerateConfig


def _show(m: dict[str, Any], cfg: VerifiedGenerateConfig) -> None:
    from rich.console import Console

    from bopask.sim.run import print_summary

    if cfg.verify_sim:
        print_summary(m["verification"])
    run_ = m["run"]
    con = Console(stderr=True)
    con.print(f"wrote {m['records']} records to {cfg.generate.out}/qa: "
              + ", ".join(f"{t} {n}" for t, n in m["counts"].items()))
    con.print(f"{run_['frames']} frames in {run_['layouts']} layouts ({run_['units_resumed']} resumed), "
              f"{run_['seconds']:.1f} s: {run_['frames_per_s']} frames/s, {run_['records_per_s']} records/s; "
              f"{run_['frames_skipped']} frames skipped (reasons in manifest.json)")
    if m["skipped"]["objects"]:
        con.print("left out for want of a model: objects "
                  + ", ".join(str(o["obj_id"]) for o in m["skipped"]["objects"]) + " (see manifest.json)")


config_command(app, "generate", VerifiedGenerateConfig, "bopask.sim.run:generate_verified", _show,
               json_help="print the manifest as one JSON object",
               help="Write pose, grasp, trajectory, rearrangement, spatial and depth questions for a BOP dataset.")
