"""`dataset_info(InfoConfig(root))`: what a BOP dataset holds and what it lacks (`bopask info`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from bopask.config import argument


@dataclass(frozen=True)
class InfoConfig:
    """What `bopask info` reads: a BOP dataset root."""

    root: Path = argument("BOP dataset root (holds models/ and split folders)")


def dataset_info(cfg: InfoConfig) -> dict:
    """Splits, scenes, frames, objects, and what is missing (depth, masks, GT), per split."""
    from bopask.io.bop import BopDataset  # trimesh, for the models: not for `bopask --help`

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


def info_lines(res: dict) -> list[str]:
    """`dataset_info` as lines of at most 80 characters: per split (and sensor), the counts, then how many
    frames have each input, then what is missing."""
    import textwrap

    head = f"{res['name']}: {len(res['objects'])} object models"
    lines = textwrap.wrap(head + (f" ({', '.join(map(str, res['objects']))})" if res["objects"] else ""), 80,
                          subsequent_indent="  ")
    for r in res["splits"]:
        n = r["frames"]
        name = r["split"] + (f" [{r['sensor']}]" if r["sensor"] else "")
        have = [("depth", "frames_with_depth"), ("GT", "frames_with_gt"), ("gt_info", "frames_with_gt_info"),
                ("masks", "frames_with_masks"), ("mask_visib", "frames_with_masks_visib"),
                ("world", "frames_with_world")]
        counts = ", ".join(f"{k} {what}{'' if k == 1 else 's'}"
                           for what, k in (("scene", r["scenes"]), ("frame", n), ("instance", r["instances"])))
        lines.append(f"{name}: {counts}")
        lines += textwrap.wrap("  ".join(f"{what} {r[k]}/{n}" for what, k in have), 80,
                               initial_indent="  ", subsequent_indent="  ")
        lines.append(f"  missing: {', '.join(r['missing']) or 'none'}")
    return lines
