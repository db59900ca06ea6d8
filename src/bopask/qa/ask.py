"""`ask(cfg)`: the same six record types for one capture folder (world frame from its depth, objects
from mask.png or else segmented above the table, named from labels.json or else described from the image)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

from PIL import Image

from bopask.answers.formats import QA_TYPES
from bopask.io.atomic import atomic_write_bytes, atomic_write_text
from bopask.io.images import HIGH_BIT_MODES, png_bytes
from bopask.qa.config import AskConfig, GenerateConfig
from bopask.qa.records import layout_records
from bopask.scene import Layout

if TYPE_CHECKING:
    from bopask.io.capture import Capture


def ask(cfg: AskConfig) -> list[dict]:
    """Records for the capture; with cfg.out, also the dataset files (as `generate` writes them)."""
    from bopask.io.capture import load_capture
    from bopask.world.capture import capture_layout

    cap = load_capture(cfg.capture)
    qa = cfg.question_config()
    layout = capture_layout(cap, qa.seed)  # without mask.png, on the segmented objects
    recs = layout_records(None, layout, qa)
    if cfg.out is not None:
        _write_out(Path(cfg.out), cap, recs, qa, layout)
    return recs


def _write_out(out: Path, cap: Capture, recs: list[dict], qa: GenerateConfig, layout: Layout) -> None:
    """OUT/images/..., OUT/qa/<type>.jsonl and OUT/manifest.json (last), each through a temporary file
    renamed into place, so an interrupted `ask` leaves no half-written file."""
    src = next(p for p in (cap.path / "rgb.png", cap.path / "rgb.jpg", cap.path / "rgb.jpeg") if p.is_file())
    with Image.open(src) as im:
        as_is = im.format == "PNG" and im.mode not in HIGH_BIT_MODES
    for rel in sorted({r["image"] for r in recs}):
        # Records name an 8-bit PNG: any other file (a JPEG, even one named .png; 16-bit gray) is re-encoded
        # from the pixels the questions were asked on.
        atomic_write_bytes(out / rel, src.read_bytes() if as_is else png_bytes(cap.rgb))
    for t in QA_TYPES:
        atomic_write_text(out / "qa" / f"{t}.jsonl", "".join(json.dumps(r) + "\n" for r in recs if r["type"] == t))
    counts = {t: sum(r["type"] == t for r in recs) for t in QA_TYPES}
    manifest = {"tool": "bopask ask", "capture": str(cap.path), "config": qa.to_json(), "counts": counts,
                "layout": _layout_json(layout)}
    atomic_write_text(out / "manifest.json", json.dumps(manifest, indent=1, default=str) + "\n")


def _layout_json(layout: Layout) -> dict:
    """The manifest's account of the capture's layout: its world frame and which objects it has depth of."""
    est, inputs = layout.world_fit, layout.capture
    assert est is not None and inputs is not None, "a capture layout"
    return {"world": est.to_json(), "residual_m": est.residual_m, "inliers": est.inliers,
            "camera_height_m": est.camera_height_m, "objects_without_depth": inputs.objects_without_depth,
            "mask_source": inputs.mask_source}
