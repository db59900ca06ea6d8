"""`layout_records`: every question-answer record of one layout (all its views, all six types).

A pure function of (dataset, layout, config): the same inputs give the same records, whatever order
layouts are processed in (each view and type draws from its own seed, see `bopask.qa.seeds`).
Record ids are `{dataset}/{split}/{scene:06d}/{im:06d}/{type}/{k}`; in a multi-sensor BOP split the
sensor joins the split part (`test_cam1`, as `Frame.key`) of the id and of the image path, and the
record says `"sensor"`, so that two sensors' images never share an id or a file.
"""

from __future__ import annotations

import re

import numpy as np

from bopask.answers.formats import QA_TYPES, format_answer
from bopask.grasp.cache import GraspCache
from bopask.io.bop import BopDataset, with_sensor
from bopask.qa.builders import BUILDERS, Item
from bopask.qa.cache import LayoutCache
from bopask.qa.config import GenerateConfig
from bopask.qa.descriptions import DescriptionTable, bare_phrase, load_descriptions
from bopask.qa.facts import ViewFacts, view_facts
from bopask.qa.grammar import compose, question_body
from bopask.qa.paraphrase import LlmParaphraser
from bopask.qa.seeds import rng_for
from bopask.scene import Layout, View

_QUALIFIED = ("the {q} {d}", "the {q} instance of the {d}")


def dataset_name(ds: BopDataset | None, cfg: GenerateConfig) -> str:
    """The dataset name of record ids: the configured one, else the root folder's name (or "capture")."""
    return cfg.dataset_name or (ds.name if ds is not None else "capture")


def descriptions_for(ds: BopDataset | None, cfg: GenerateConfig) -> DescriptionTable:
    """The object descriptions of the dataset (built-in table, its models/objects.json, cfg.descriptions)."""
    models_dir = None
    if ds is not None:
        models_dir = next((ds.root / s for s in ("models", "models_eval") if (ds.root / s).is_dir()), None)
    return load_descriptions(dataset_name(ds, cfg), models_dir, cfg.descriptions)


def _name(f: ViewFacts, k: int, table: DescriptionTable, rng: np.random.Generator) -> str:
    o = f.layout.objects[f.index[k]]
    descs = (bare_phrase(o.label),) if o.label else table.of(int(f.obj_id[k]))
    d = descs[int(rng.integers(len(descs)))]
    quals = f.qualifiers[k]
    if not quals:
        return f"the {d}"
    q = quals[int(rng.integers(len(quals)))]
    return _QUALIFIED[int(rng.integers(len(_QUALIFIED)))].format(q=q, d=d)


def split_part(view: View, split: str) -> str:
    """The split as ids and image paths name it: `split`, or `split_sensor` for a multi-sensor frame."""
    return with_sensor(split, view.frame.sensor if view.frame is not None else None)


def image_relpath(view: View, dataset: str, split: str, scene_id: int) -> str:
    """Where a view's image lies under OUT: images/{dataset}/{split[_sensor]}/{scene:06d}/{im:06d}{ext}."""
    # A 16/32-bit image is placed as the 8-bit PNG the questions were asked on (`to_uint8`).
    ext = view.frame.rgb_path.suffix.lower() if view.frame is not None and view.frame.rgb_8bit else ".png"
    return f"images/{dataset}/{split_part(view, split)}/{scene_id:06d}/{view.im_id:06d}{ext}"


def _where(layout: Layout, view: View, ds: BopDataset | None, cfg: GenerateConfig) -> tuple[str, str, int]:
    if view.frame is not None:
        return dataset_name(ds, cfg), view.frame.split, view.frame.scene_id
    name = layout.capture.name if layout.capture is not None else "capture"
    split = re.sub(r"[^A-Za-z0-9_.-]+", "_", name) or "capture"
    return dataset_name(ds, cfg), split, 0  # a capture is one scene


def _record(item: Item, k: int, f: ViewFacts, where: tuple[str, str, int], table: DescriptionTable,
            rng: np.random.Generator, cfg: GenerateConfig, para: LlmParaphraser | None) -> dict:
    dataset, split, scene_id = where
    names = {slot: _name(f, kk, table, rng) for slot, kk in item.refs.items()}
    body = question_body(item.qtype, rng, **names, **({"rel": item.rel} if item.rel else {}))
    if para is not None:
        body, _ = para.rewrite(body, list(names.values()))
    size = f.size
    sensor = {"sensor": f.view.frame.sensor} if f.view.frame is not None and f.view.frame.sensor else {}
    return {
        "id": f"{dataset}/{split_part(f.view, split)}/{scene_id:06d}/{f.view.im_id:06d}/{item.qtype}/{k}",
        "dataset": dataset, "split": split, **sensor, "scene_id": scene_id, "im_id": int(f.view.im_id),
        "image": image_relpath(f.view, dataset, split, scene_id),
        "image_size": [size[0], size[1]],
        "type": item.qtype,
        "question": compose(body, item.qtype, size, "paper", cfg.coords),
        "answer": format_answer(item.qtype, item.target, size, cfg.coords, "paper"),
        "target": item.target,
    }


def layout_records(ds: BopDataset | None, layout: Layout, cfg: GenerateConfig,
                   notes: list[dict] | None = None, grasp_cache: GraspCache | None = None) -> list[dict]:
    """Records of every view of `layout`, in (im_id, type, k) order.

    ds: the BOP dataset (None for a capture layout). notes: if given, receives one
    {"scene_id", "im_id", "type", "reason"} per question candidate that was dropped. grasp_cache: see
    `LayoutCache`.
    """
    table = descriptions_for(ds, cfg)
    models = ds.models if ds is not None and ds.has_models else None
    cache = LayoutCache(layout, cfg.seed, models, grasp_cache)
    para = None
    if cfg.llm_url:
        para = LlmParaphraser(cfg.llm_url, cfg.llm_model, cfg.llm_cache or (cfg.out / "llm_cache"))
    out = []
    for view in sorted(layout.views, key=lambda v: v.im_id):
        f = view_facts(layout, view, models, cfg.relations)
        where = _where(layout, view, ds, cfg)
        for qtype in QA_TYPES:
            if qtype not in cfg.types:
                continue
            why: list[str] = []
            rng = rng_for(cfg.seed, where[0], where[1], where[2], view.im_id, qtype)
            items = BUILDERS[qtype](f, cfg, rng, cache, why)
            if not items and not why:
                why.append(f"{qtype}: no object or pair qualifies")
            if notes is not None:
                notes.extend({"scene_id": where[2], "im_id": int(view.im_id), "type": qtype, "reason": r}
                             for r in dict.fromkeys(why))
            out.extend(_record(it, k, f, where, table, rng, cfg, para) for k, it in enumerate(items))
    return out
