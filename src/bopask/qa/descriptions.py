"""Object descriptions: built-in tables per BOP dataset (package data), the synthetic dataset's own
`models/objects.json`, and a user JSON file that overrides both.

Each object has several descriptions, the first a short name, the others attribute-rich phrases; all are
noun phrases without an article ("can of alphabet soup"), the question adds "the".

Datasets whose objects have no published names (T-LESS, HANDAL) get numbered generic names; where the
dataset's models_info.json is at hand they also get `sized` phrases built from it — the largest extent
in cm and a shape word (round: a continuous symmetry; long; flat) — which are true of the object and
visible in the image, unlike its number alone.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from bopask.errors import InputError
from bopask.io.images import int_key, read_json

BUILTIN_TABLES = ("hope", "ycbv", "lm", "tless", "handal")
_DEFAULT_GENERIC = ("object {obj_id}", "object number {obj_id}")
_ARTICLES = ("the ", "a ", "an ")
LONG_RATIO = 2.5  # largest extent over the middle one above which an object is "long"
FLAT_RATIO = 0.3  # smallest extent over the middle one under which an object is "flat"


def bare_phrase(phrase: str) -> str:
    """The phrase without a leading article or final period: "A red mug." → "red mug"."""
    p = phrase.strip().rstrip(".")
    low = p.lower()
    for a in _ARTICLES:
        if low.startswith(a):
            return p[len(a):]
    return p


@dataclass(frozen=True)
class DescriptionTable:
    """Descriptions per obj_id; `generic` ones (with `{obj_id}`) for ids the table does not name."""

    dataset: str
    objects: dict[int, tuple[str, ...]]
    generic: tuple[str, ...] = _DEFAULT_GENERIC
    source: str = ""

    def of(self, obj_id: int) -> tuple[str, ...]:
        """Descriptions (≥ 1) of obj_id, short name first."""
        got = self.objects.get(int(obj_id))
        return got if got else tuple(g.format(obj_id=obj_id) for g in self.generic)


def shape_and_size(entry: dict) -> dict[str, str]:
    """Template fields of a models_info.json entry (mm): {"shape_": "round " | "long " | "flat " | "",
    "size": "6 cm" (largest extent, whole cm, at least 1), "dim": "long" | "across"}."""
    ext = np.sort(np.array([entry["size_x"], entry["size_y"], entry["size_z"]], float))[::-1]
    long = ext[0] > LONG_RATIO * ext[1]
    if entry.get("symmetries_continuous"):
        shape = "round "
    elif long:
        shape = "long "
    elif ext[2] < FLAT_RATIO * ext[1]:
        shape = "flat "
    else:
        shape = ""
    return {"shape_": shape, "size": f"{max(1, round(ext[0] / 10))} cm", "dim": "long" if long else "across"}


def _sized(templates: list[str], models_dir: Path | None) -> dict[int, tuple[str, ...]]:
    """Descriptions of every object of models_dir/models_info.json from the table's `sized` templates."""
    p = None if models_dir is None else Path(models_dir) / "models_info.json"
    if not templates or p is None or not p.is_file():
        return {}
    out = {}
    for k, entry in read_json(p).items():
        try:
            fields = shape_and_size(entry) | {"obj_id": int(k)}
        except (KeyError, TypeError, ValueError):
            continue  # a malformed entry keeps the numbered generic names; the model reader reports it
        out[int(k)] = tuple(t.format(**fields) for t in templates)
    return out


def _builtin(name: str) -> dict | None:
    key = name.lower()
    for t in BUILTIN_TABLES:
        d = json.loads(resources.files("bopask.qa").joinpath(f"data/{t}.json").read_text(encoding="utf-8"))
        if key == d["dataset"] or key in d.get("aliases", []):
            return d
    return None


def _parse_objects(raw: object, path: Path | str) -> dict[int, tuple[str, ...]]:
    """{"<obj_id>": "text" | ["text", ...]} → {obj_id: (bare texts)}."""
    if not isinstance(raw, dict):
        raise InputError('must map object ids to descriptions: {"1": ["short name", "longer phrase"]}', path)
    out = {}
    for k, v in raw.items():
        oid = int_key(k, "object id", path)
        texts = [v] if isinstance(v, str) else v
        if not isinstance(texts, list) or not texts or not all(isinstance(t, str) and t.strip() for t in texts):
            raise InputError(f"object {k}: descriptions must be a non-empty string or list of strings", path)
        out[oid] = tuple(bare_phrase(t) for t in texts)
    return out


def _synthetic(models_dir: Path) -> dict[int, tuple[str, ...]]:
    """`models/objects.json` written by `bopask synth`: {"<obj_id>": {"name", "short", "long", ...}} or lists."""
    p = models_dir / "objects.json"
    if not p.is_file():
        return {}
    raw = read_json(p)
    rows = raw.get("objects", raw) if isinstance(raw, dict) else raw
    if isinstance(rows, list):
        rows = {str(r.get("obj_id", i + 1)): r for i, r in enumerate(rows)}
    out = {}
    for k, v in rows.items():
        if isinstance(v, dict):
            texts = [v[f] for f in ("name", "short", "long", "description") if isinstance(v.get(f), str)]
            texts += [t for t in v.get("descriptions", []) if isinstance(t, str)]
            v = list(dict.fromkeys(bare_phrase(t) for t in texts))
        out |= _parse_objects({k: v}, p) if v else {}
    return out


def load_descriptions(dataset: str, models_dir: Path | None = None, override: Path | None = None) -> DescriptionTable:
    """The description table of a dataset: built-in table (by name or alias), then the dataset's own
    models/objects.json, then the user's override file, each replacing the objects it names."""
    d = _builtin(dataset) or {"dataset": dataset, "objects": {}}
    objects = _parse_objects(d["objects"], f"bopask/qa/data/{d['dataset']}.json")
    generic = tuple(d.get("generic", _DEFAULT_GENERIC))
    sized = _sized(d.get("sized", []), models_dir)
    objects |= {oid: (generic[0].format(obj_id=oid), *texts) for oid, texts in sized.items() if oid not in objects}
    if models_dir is not None:
        objects |= _synthetic(Path(models_dir))
    if override is not None:
        objects |= _parse_objects(read_json(Path(override)), override)
    return DescriptionTable(d["dataset"], objects, generic, d.get("source", ""))
