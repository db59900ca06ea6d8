"""`ask(cfg)`: the same six record types for one capture folder (world frame from its depth, objects
from mask.png, named from labels.json)."""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass, replace
from pathlib import Path

from bopask.errors import InputError
from bopask.qa.config import GenerateConfig
from bopask.qa.records import layout_records
from bopask.score.formats import QA_TYPES


@dataclass(frozen=True)
class AskConfig:
    capture: Path
    out: Path | None = None  # write OUT/qa/*.jsonl, the image and a manifest; None: only return records
    qa: GenerateConfig = GenerateConfig(dataset_name="capture")


def ask(cfg: AskConfig) -> list[dict]:
    """Records for the capture; with cfg.out, also the dataset files (as `generate` writes them)."""
    from bopask.io.capture import load_capture
    from bopask.world.capture import capture_layout

    cap = load_capture(cfg.capture)
    if cap.instance_mask is None:
        raise InputError("no mask.png: questions need the objects' instance ids", cfg.capture / "mask.png")
    layout = capture_layout(cap, cfg.qa.seed)
    layout.meta |= {"instance_mask": cap.instance_mask, "capture_name": cap.path.resolve().name}
    qa = replace(cfg.qa, dataset_name=cfg.qa.dataset_name or "capture")
    recs = layout_records(None, layout, qa)
    if cfg.out is not None:
        out = Path(cfg.out)
        (out / "qa").mkdir(parents=True, exist_ok=True)
        for t in QA_TYPES:
            (out / "qa" / f"{t}.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs if r["type"] == t),
                                                    encoding="utf-8")
        src = next(p for p in (cap.path / "rgb.png", cap.path / "rgb.jpg", cap.path / "rgb.jpeg") if p.is_file())
        for rel in sorted({r["image"] for r in recs}):
            (out / rel).parent.mkdir(parents=True, exist_ok=True)
            if src.suffix == ".png":
                shutil.copyfile(src, out / rel)
            else:  # records name a .png: re-encode the capture's JPEG
                from bopask.io.images import write_png

                write_png(out / rel, cap.rgb)
        counts = {t: sum(r["type"] == t for r in recs) for t in QA_TYPES}
        manifest = {"tool": "bopask ask", "capture": str(cfg.capture), "config": qa.to_json(), "counts": counts,
                    "layout": {k: layout.meta[k] for k in ("world", "residual_m", "inliers", "camera_height_m",
                                                           "objects_without_depth") if k in layout.meta}}
        (out / "manifest.json").write_text(json.dumps(manifest, indent=1, default=str) + "\n", encoding="utf-8")
    return recs
