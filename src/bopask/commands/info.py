"""`bopask info ROOT`: what a BOP dataset holds and what it lacks."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import typer

from bopask.app import app, emit_json


@dataclass(frozen=True)
class InfoConfig:
    """What `bopask info` reads: a BOP dataset root."""

    root: Path
    json: bool = False


def dataset_info(cfg: InfoConfig) -> dict:
    """Splits, scenes, frames, objects, and what is missing (depth, masks, GT), per split."""
    from bopask.io.bop import BopDataset

    ds = BopDataset(cfg.root)
    out: dict = {"root": str(cfg.root), "name": ds.name, "splits": []}
    out["objects"] = ds.models.obj_ids if ds.has_models else []
    out["has_models"] = ds.has_models
    for split in ds.splits():
        for sensor in ds.sensors(split):
            row = {"split": split, "sensor": sensor, "scenes": 0, "frames": 0, "instances": 0,
                   "frames_with_depth": 0, "frames_with_gt": 0, "frames_with_gt_info": 0,
                   "frames_with_masks": 0, "frames_with_masks_visib": 0, "frames_with_world": 0,
                   "objects_seen": set()}
            for sid in ds.scene_ids(split):
                sc = ds.scene(split, sid, sensor)
                row["scenes"] += 1
                for fr in sc.frames():
                    row["frames"] += 1
                    row["instances"] += len(fr.instances)
                    row["frames_with_depth"] += fr.has_depth
                    row["frames_with_gt"] += bool(fr.instances)
                    row["frames_with_gt_info"] += bool(fr.instances) and fr.instances[0].gt_info is not None
                    row["frames_with_masks"] += fr.has_masks(visible=False)
                    row["frames_with_masks_visib"] += fr.has_masks(visible=True)
                    row["frames_with_world"] += fr.camera.T_cam_from_world is not None
                    row["objects_seen"].update(i.obj_id for i in fr.instances)
            row["objects_seen"] = sorted(row["objects_seen"])
            n = row["frames"]
            row["missing"] = [what for what, k in [("depth", "frames_with_depth"), ("gt", "frames_with_gt"),
                                                    ("gt_info", "frames_with_gt_info"), ("mask", "frames_with_masks"),
                                                    ("mask_visib", "frames_with_masks_visib")] if row[k] < n]
            out["splits"].append(row)
    return out


@app.command()
def info(root: Path = typer.Argument(..., help="BOP dataset root (holds models/ and split folders)"),
         json: bool = typer.Option(False, "--json", help="print one JSON object")) -> None:
    """Show splits, scenes, frames and objects of a BOP dataset, and what is missing."""
    cfg = InfoConfig(root, json)
    res = dataset_info(cfg)
    if cfg.json:
        emit_json(res | {"config": {k: str(v) for k, v in asdict(cfg).items()}})
        return
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"{res['name']}  ({len(res['objects'])} object models)")
    for c in ("split", "scenes", "frames", "instances", "depth", "GT", "masks", "mask_visib", "world", "missing"):
        t.add_column(c)
    for r in res["splits"]:
        n = r["frames"]
        t.add_row(r["split"] + (f" [{r['sensor']}]" if r["sensor"] else ""), str(r["scenes"]), str(n),
                  str(r["instances"]), f"{r['frames_with_depth']}/{n}", f"{r['frames_with_gt']}/{n}",
                  f"{r['frames_with_masks']}/{n}", f"{r['frames_with_masks_visib']}/{n}",
                  f"{r['frames_with_world']}/{n}", ", ".join(r["missing"]) or "-")
    Console().print(t)
