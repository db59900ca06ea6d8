"""Whether a dataset folder is whole enough to export: its manifest, every record's keys and images."""

from __future__ import annotations

from pathlib import Path

from bopask.errors import InputError

# Record keys every export format reads.
_RECORD_KEYS = ("id", "dataset", "split", "scene_id", "image", "image_size", "type", "question", "answer", "target")


def check_dataset(out: Path) -> None:
    """Raise InputError naming the file when OUT's manifest or records are not whole enough to export
    (a manifest that is not an object with a config, a record lacking a key, an image that is missing,
    outside OUT, unreadable, not 8-bit or not of the record's image_size)."""
    from bopask.answers.records import iter_records_in_files
    from bopask.io.images import check_rgb_mode, image_header, read_json, verify_image

    mpath = out / "manifest.json"
    if mpath.is_file():
        m = read_json(mpath)
        if not isinstance(m, dict) or not isinstance(m.get("config"), dict):
            raise InputError("not a manifest written by `bopask generate` (needs a config object)", mpath)
    checked: set[tuple[Path, tuple[int, ...]]] = set()
    for path, rec in iter_records_in_files(out):
        lacks = [k for k in _RECORD_KEYS if k not in rec]
        if lacks:
            raise InputError(f"record {rec['id']!r} lacks {', '.join(lacks)}", path)
        image = out / rec["image"]
        if not image.resolve().is_relative_to(out.resolve()):
            raise InputError(f"image of record {rec['id']!r} lies outside the dataset folder", image)
        if not image.is_file():
            raise InputError(f"image of record {rec['id']!r} not found", image)
        if (image, tuple(rec["image_size"])) not in checked:  # each image once, against each size it is said to have
            verify_image(image, tuple(rec["image_size"]))
            check_rgb_mode(image_header(image)[1], image)
            checked.add((image, tuple(rec["image_size"])))
