"""The `generate` driver: BOP scenes → layouts (the work units) → records → a self-contained OUT.

Each unit's records are written to `OUT/units/<layout key>.jsonl` through a temporary file renamed
when complete, so an interrupted run resumes where it stopped (units of an identical configuration
are kept); then `assemble` writes `OUT/qa/<type>.jsonl` in (scene, image, type, k) order, links or
copies the images, and writes `OUT/manifest.json`. Same configuration → byte-identical files.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import shutil
import sys
from collections import Counter
from pathlib import Path

from bopask import __version__
from bopask.errors import FrameSkipped, InputError
from bopask.io.bop import BopDataset
from bopask.qa.config import GenerateConfig
from bopask.qa.records import dataset_name, image_relpath, layout_records
from bopask.scene import Layout
from bopask.score.formats import QA_TYPES

# Options that do not change what is written.
_NEUTRAL = ("out", "progress", "link_images", "llm_cache")


def config_hash(cfg: GenerateConfig) -> str:
    d = {k: v for k, v in cfg.to_json().items() if k not in _NEUTRAL}
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode("utf-8")).hexdigest()[:16]


def _dump_line(rec: dict) -> str:
    return json.dumps(rec, ensure_ascii=False, separators=(", ", ": ")) + "\n"


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def unit_path(units_dir: Path, layout: Layout) -> Path:
    return units_dir / (layout.key.replace("/", "__") + ".jsonl")


def run_unit(ds: BopDataset, layout: Layout, cfg: GenerateConfig, path: Path) -> Path:
    """Write one layout's records (JSONL) and its side file (notes, images, layout meta); returns `path`."""
    notes: list[dict] = []
    recs = layout_records(ds, layout, cfg, notes)
    name = dataset_name(ds, cfg)
    images = {image_relpath(v, name, v.frame.split, v.frame.scene_id): str(v.frame.rgb_path)
              for v in layout.views if v.frame is not None}
    side = {"layout": layout.key, "frames": sorted(v.im_id for v in layout.views), "world_source": layout.world_source,
            "notes": notes, "images": images}
    _write_atomic(path.with_suffix(".side.json"), json.dumps(side, sort_keys=True))
    _write_atomic(path, "".join(_dump_line(r) for r in recs))
    return path


def _place_image(src: Path, dst: Path, link: bool) -> None:
    if dst.exists():
        return
    dst.parent.mkdir(parents=True, exist_ok=True)
    if link:
        try:
            os.link(src, dst)
            return
        except OSError:
            pass  # another filesystem, or links not allowed: copy
    shutil.copyfile(src, dst)


def _frames_of(ds: BopDataset, cfg: GenerateConfig, scene_id: int) -> tuple[list[int], list[dict]]:
    ids = ds.scene(cfg.split, scene_id).im_ids
    if cfg.frames is None:
        return ids, []
    have = set(ids)
    return ([i for i in ids if i in set(cfg.frames)],
            [{"scene_id": scene_id, "im_id": int(i), "reason": "not in the scene"} for i in cfg.frames if i not in have])


def _skip_row(e: FrameSkipped) -> dict:
    parts = (e.path or "").split("/")
    try:
        return {"scene_id": int(parts[-2]), "im_id": int(parts[-1]), "reason": e.message}
    except (IndexError, ValueError):
        return {"frame": e.path, "reason": e.message}


def assemble(out: Path, unit_files: list[Path], link_images: bool) -> dict:
    """Merge unit files into OUT/qa/<type>.jsonl (sorted), place images; returns counts and notes."""
    recs, notes, layouts, images = [], [], [], {}
    for p in unit_files:
        side = json.loads(p.with_suffix(".side.json").read_text(encoding="utf-8"))
        recs += [json.loads(line) for line in p.read_text(encoding="utf-8").splitlines() if line]
        notes += side["notes"]
        images |= side["images"]
        layouts.append({k: side[k] for k in ("layout", "frames", "world_source")})
    recs.sort(key=lambda r: (r["scene_id"], r["im_id"], QA_TYPES.index(r["type"]), int(r["id"].rsplit("/", 1)[1])))
    qa = out / "qa"
    qa.mkdir(parents=True, exist_ok=True)
    counts = Counter(r["type"] for r in recs)
    for t in QA_TYPES:
        _write_atomic(qa / f"{t}.jsonl", "".join(_dump_line(r) for r in recs if r["type"] == t))
    for rel in sorted({r["image"] for r in recs}):
        _place_image(Path(images[rel]), out / rel, link_images)
    grouped: dict[tuple[str, str], list] = {}
    for n in notes:
        grouped.setdefault((n["type"], n["reason"]), []).append([n["scene_id"], n["im_id"]])
    skipped_q = [{"type": t, "reason": r, "count": len(fr), "frames": sorted(fr)} for (t, r), fr in sorted(grouped.items())]
    with_q = {(r["scene_id"], r["im_id"]) for r in recs}
    return {"counts": {t: counts.get(t, 0) for t in QA_TYPES}, "records": len(recs), "layouts": layouts,
            "frames_with_questions": len(with_q), "skipped_questions": skipped_q}


def _versions() -> dict:
    import numpy
    import scipy

    return {"bopask": __version__, "python": platform.python_version(), "numpy": numpy.__version__,
            "scipy": scipy.__version__}


def generate(cfg: GenerateConfig) -> dict:
    """Write the dataset of `cfg` under cfg.out and return its manifest (also OUT/manifest.json)."""
    from tqdm import tqdm

    from bopask.world.layouts import scene_layouts

    ds = BopDataset(cfg.root, name=cfg.dataset_name)
    if not ds.has_models:
        raise InputError("no models/models_info.json: generate needs the object models", ds.root / "models")
    scene_ids = list(cfg.scenes) if cfg.scenes is not None else ds.scene_ids(cfg.split)
    for s in scene_ids:
        ds.scene(cfg.split, s)  # raises InputError naming the valid scenes
    out = Path(cfg.out)
    units = out / "units"
    h = config_hash(cfg)
    stamp = units / "config_hash.txt"
    if units.is_dir() and (not stamp.is_file() or stamp.read_text().strip() != h):
        shutil.rmtree(units)  # units of another configuration cannot be reused
    units.mkdir(parents=True, exist_ok=True)
    stamp.write_text(h + "\n")
    frames_per_scene = {s: _frames_of(ds, cfg, s) for s in scene_ids}
    skipped = [row for _, bad in frames_per_scene.values() for row in bad]
    n_frames = sum(len(ids) for ids, _ in frames_per_scene.values())
    unit_files = []
    with tqdm(total=n_frames, desc="generate", unit="frame", file=sys.stderr, disable=not cfg.progress) as bar:
        for s in scene_ids:
            ids, _ = frames_per_scene[s]
            errs: list[FrameSkipped] = []
            layouts = scene_layouts(ds, cfg.split, s, cfg.layout_config(), frames=ids, skipped=errs)
            skipped += [_skip_row(e) for e in errs]
            bar.update(len(errs))
            for lay in layouts:
                p = unit_path(units, lay)
                unit_files.append(p if p.is_file() and p.with_suffix(".side.json").is_file()
                                  else run_unit(ds, lay, cfg, p))
                bar.update(len(lay.views))
    summary = assemble(out, unit_files, cfg.link_images)
    manifest = {
        "tool": "bopask generate", "version": __version__, "versions": _versions(),
        "config": cfg.to_json(), "config_hash": h,
        "seeds": {"seed": cfg.seed, "per_question": "numpy SeedSequence([seed, crc32('dataset/split/scene/im/type')])",
                  "per_path": "SeedSequence([seed, crc32('layout key/i/j')])", "layouts": cfg.seed},
        "source": {"root": str(cfg.root), "dataset": dataset_name(ds, cfg), "split": cfg.split, "scenes": scene_ids,
                   "frames_requested": n_frames + sum(len(b) for _, b in frames_per_scene.values())},
        "counts": summary["counts"], "records": summary["records"],
        "frames_with_questions": summary["frames_with_questions"],
        "files": {t: f"qa/{t}.jsonl" for t in QA_TYPES},
        "layouts": summary["layouts"],
        "skipped": {"frames": sorted(skipped, key=lambda r: (r.get("scene_id", -1), r.get("im_id", -1))),
                    "questions": summary["skipped_questions"]},
    }
    _write_atomic(out / "manifest.json", json.dumps(manifest, indent=1) + "\n")
    return manifest
