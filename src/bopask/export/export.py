"""`export(cfg)`: a generated OUT → trainer files under OUT/export/<format>/ (train and val by scene)."""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, get_args

from bopask.answers.dialects import DIALECTS
from bopask.answers.formats import STYLES
from bopask.answers.records import iter_records
from bopask.config import argument, option, text_or_none
from bopask.errors import InputError
from bopask.export.check import check_dataset
from bopask.export.convert import Scene, convert_record, iter_by_type, read_manifest, scene_of, val_scenes
from bopask.export.writers import HfParquetWriter, JsonArrayWriter, llava_row, sharegpt_row

Format = Literal["llava", "sharegpt", "hf", "lmms-eval", "bop-ask-eval"]
FORMATS: tuple[str, ...] = get_args(Format)
# Benchmark formats: every record is a test question, no scene split.
BENCHMARKS = ("lmms-eval", "bop-ask-eval")


@dataclass(frozen=True)
class ExportConfig:
    """What `bopask export` writes: the trainer format, coordinate dialect, answer style and scene split."""

    out: Path = argument("folder written by `bopask generate`")
    format: Format = option("llava", "llava | sharegpt | hf | lmms-eval | bop-ask-eval")
    coords: str | None = option(None, "pixel, normalized, per-mille, percent, or a -yx variant (default: as "
                                "generated)", parse=text_or_none)
    style: str = option("paper", "paper (BOP-Ask Table 1) | list")
    val_fraction: float = option(0.1, "share of scenes in val")
    seed: int = option(0, "seed of the train/val split of the scenes")
    dest: Path | None = option(None, "output folder (default OUT/export/FORMAT)")

    def __post_init__(self) -> None:
        if self.format not in FORMATS:
            raise InputError(f"unknown format {self.format!r}; choose one of {', '.join(FORMATS)}")
        if self.style not in STYLES:
            raise InputError(f"unknown style {self.style!r}; choose one of {', '.join(STYLES)}")
        if self.coords is not None and self.coords not in DIALECTS:
            raise InputError(f"unknown coordinate dialect {self.coords!r}; choose one of {', '.join(DIALECTS)}")
        if not 0.0 <= self.val_fraction <= 1.0:
            raise InputError(f"--val-fraction must be a share between 0 and 1, got {self.val_fraction}")


def export(cfg: ExportConfig) -> dict:
    """Write the export; returns {"format", "coords", "style", "files": {split: path}, "counts": {split: n}}."""
    check_dataset(cfg.out)
    manifest = read_manifest(cfg.out)
    src_dialect = manifest["config"].get("coords", "pixel")
    dialect, style = cfg.coords or src_dialect, cfg.style
    if cfg.format == "bop-ask-eval":
        if cfg.coords not in (None, "normalized"):
            raise InputError(f"bop-ask-eval is written as the published set is, in normalized (0-1) coordinates; "
                             f"drop --coords {cfg.coords}")
        dialect, style = "normalized", "list"
    if dialect not in DIALECTS:
        raise InputError(f"unknown coordinate dialect {dialect!r}; choose one of {', '.join(DIALECTS)}")
    # A first pass checks every record and finds the scenes; the second converts and writes, a record at a time.
    scenes = {scene_of(r) for r in iter_records(cfg.out)}

    def converted() -> Iterator[dict]:
        for r in iter_by_type(cfg.out):
            try:
                yield convert_record(r, ("paper", src_dialect), dialect, style)
            except ValueError as e:
                raise InputError(str(e), cfg.out / "qa") from None

    dest = cfg.dest or (cfg.out / "export" / cfg.format)
    if cfg.format in BENCHMARKS:
        files, counts = _write_benchmark(cfg.format, dest, converted(), cfg.out)
        return _write_info(dest, cfg.format, (dialect, style), {"test": counts}, set(), files, cfg.out)
    val = val_scenes(scenes, cfg.val_fraction, cfg.seed)
    counts: dict[str, Counter] = {"train": Counter(), "val": Counter()}
    paths = {name: dest / f"{name}.{'parquet' if cfg.format == 'hf' else 'json'}" for name in counts}
    writers: dict[str, JsonArrayWriter | HfParquetWriter] = {}
    if cfg.format != "hf":  # the JSON formats write both splits, an empty one as []
        writers = {name: JsonArrayWriter(p) for name, p in paths.items()}
    to_row = llava_row if cfg.format == "llava" else sharegpt_row
    for r in converted():
        name = "val" if scene_of(r) in val else "train"
        counts[name][r["type"]] += 1
        if cfg.format == "hf":
            if name not in writers:
                writers[name] = HfParquetWriter(paths[name], cfg.out)
            writers[name].write(r)
        else:
            writers[name].write(to_row(r))
    for w in writers.values():
        w.close()
    files = {k: v for k, v in paths.items() if k in writers}
    if cfg.format == "hf":
        from bopask.export.card import card_text

        opts = {"coords": dialect, "style": style, "val_fraction": cfg.val_fraction, "seed": cfg.seed}
        dest.mkdir(parents=True, exist_ok=True)
        (dest / "README.md").write_text(card_text(manifest, counts, files, opts), encoding="utf-8")
    notes = []
    if cfg.val_fraction > 0 and not val:
        # the split is by whole scenes, so that no view of a val scene is trained on
        n = len(scenes)
        notes.append(f"val is empty: the dataset has {n} scene{'s' if n != 1 else ''} and val takes whole scenes "
                     "(at least one of two or more); generate more scenes for a val split")
    return _write_info(dest, cfg.format, (dialect, style), counts, val, files, cfg.out, notes)


def _write_benchmark(fmt: str, dest: Path, recs: Iterable[dict], out: Path) -> tuple[dict[str, Path], Counter]:
    from bopask.export.bop_ask_eval import write_bop_ask_eval
    from bopask.export.lmms import write_lmms_task

    return (write_lmms_task if fmt == "lmms-eval" else write_bop_ask_eval)(dest, recs, out)


def _write_info(dest: Path, fmt: str, written: tuple[str, str], counts: dict[str, Counter], val: set[Scene],
                files: dict[str, Path], out: Path, notes: list[str] | None = None) -> dict:
    """Write and return `export.json`: format, (dialect, style) written, files, counts per split (from
    {split: {type: n}}), val scenes, the folder written (`dest`) and, when there is something to say (an empty
    val split), `notes`."""
    info = {"format": fmt, "coords": written[0], "style": written[1], "image_folder": str(out),
            "files": {k: str(v) for k, v in files.items()},
            "counts": {k: sum(v.values()) for k, v in counts.items()},
            "val_scenes": sorted(f"{ds}/{split}/{scene_id:06d}" for ds, split, scene_id in val),
            "dest": str(dest)}
    if notes:
        info["notes"] = notes
    dest.mkdir(parents=True, exist_ok=True)
    (dest / "export.json").write_text(json.dumps(info, indent=1) + "\n", encoding="utf-8")
    return info
