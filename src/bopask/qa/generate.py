"""The `generate` driver: BOP scenes → layouts (the work units) → records → a self-contained OUT.

Units are the static layouts of each scene and sensor (`scene_frame_groups`, from the GT poses alone; a
multi-sensor BOP scene gives each of its sensors' frames their own layouts). They run on
an engine (in-process, a local process pool, or Ray); the worker that runs a unit places its images and
stores its records in `OUT/.units/` through temporary files renamed when complete, so a killed run resumes
where it stopped (units of an identical configuration are kept). As units are stored, the driver streams
them in unit order (scene, sensor, first frame) into `OUT/qa/<type>-NNNNN.jsonl` shards of `shard_size`
records (`bopask.scale.shards`), then writes `OUT/manifest.json` with the shard index. The same
configuration gives byte-identical files whatever the engine, worker count and interruptions; only
`manifest.run` (timings) differs between runs.
"""

from __future__ import annotations

import hashlib
import json
import platform
import shutil
import time
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from functools import lru_cache, partial
from pathlib import Path

from bopask import __version__
from bopask.answers.formats import QA_TYPES
from bopask.errors import FrameSkipped, InputError
from bopask.grasp.cache import GraspCache
from bopask.io.atomic import atomic_copy, atomic_write_bytes, atomic_write_text
from bopask.io.bop import BopDataset, FrameMiss
from bopask.io.images import png_bytes, read_rgb
from bopask.progress import Progress
from bopask.qa.config import GenerateConfig
from bopask.qa.records import dataset_name, image_relpath, layout_records
from bopask.scale.engine import EngineConfig, open_engine
from bopask.scale.shards import ShardWriter, read_state
from bopask.scale.store import UnitStore

# What a unit imports (open3d, trimesh, scipy, the planners): preloaded by a forkserver pool (off Linux).
_UNIT_MODULES = ("bopask.world.layouts", "bopask.qa.records", "bopask.grasp.api", "bopask.plan.api")


def config_hash(cfg: GenerateConfig) -> str:
    """16 hex digits of the whole `OutputConfig` and the bopask version: stored units are reused only under it
    (so not after an upgrade, whatever the run options)."""
    d = {"bopask": __version__, "config": cfg.output_config().to_json()}
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode("utf-8")).hexdigest()[:16]


def record_line(rec: dict) -> str:
    """One record as the line OUT/qa/*.jsonl holds it."""
    return json.dumps(rec, ensure_ascii=False, separators=(", ", ": ")) + "\n"


@dataclass(frozen=True)
class Unit:
    """One work unit: a static layout of a scene (of one sensor's frames in a multi-sensor scene), as its
    image ids."""

    scene_id: int
    frames: tuple[int, ...]
    sensor: str | None = None  # the `{sensor}` suffix of a multi-sensor scene's files; None: classic files

    @property
    def id(self) -> str:
        """`{scene:06d}/layout_{first:06d}`, or `{scene:06d}/{sensor}/layout_{first:06d}`: stable, unique."""
        sensor = f"{self.sensor}/" if self.sensor else ""
        return f"{self.scene_id:06d}/{sensor}layout_{self.frames[0]:06d}"


@lru_cache(maxsize=4)
def _dataset(root: str, name: str | None) -> BopDataset:
    # One reader per process (forked workers inherit the parent's), so scenes and models are parsed once.
    return BopDataset(root, name=name)


def model_cache_dir(cfg: GenerateConfig) -> str:
    """Where the models' grasp candidates persist, shared by every worker: OUT/.cache/models."""
    return str(Path(cfg.out) / ".cache" / "models")


@lru_cache(maxsize=4)
def _grasp_cache(folder: str) -> GraspCache:
    # One per process and run folder, beside `_dataset`'s models: what one unit derives the next reuses.
    return GraspCache(folder)


def warm_job(cfg: GenerateConfig, obj_id: int) -> int:
    """Compute and persist one model's model-frame grasp candidates (a unit of the warm-up)."""
    from bopask.grasp.api import warm_model_grasps

    warm_model_grasps(_dataset(str(cfg.root), cfg.dataset_name).models.get(obj_id), _grasp_cache(model_cache_dir(cfg)))
    return obj_id


def _objects_shown(ds: BopDataset, cfg: GenerateConfig, unit: Unit) -> list[int]:
    """obj_id of every modelled instance (models_info entry and mesh file) in the unit's frames (with
    repeats: one per instance and frame)."""
    from bopask.perception.masks import has_model

    sc = ds.scene(cfg.split, unit.scene_id, unit.sensor)
    return [o for im in unit.frames for o in sc.gt_obj_ids(im) if has_model(ds.models, o)]


def load_meshes(ds: BopDataset, cfg: GenerateConfig, units: list[Unit]) -> dict[Unit, list[int]]:
    """Read every mesh the units show, so a malformed PLY is bad input before OUT is touched (forked
    workers then inherit the parsed meshes); returns what each unit shows (`_objects_shown`)."""
    shown = {u: _objects_shown(ds, cfg, u) for u in units}
    for o in sorted({o for objs in shown.values() for o in objs}):
        ds.models.get(o)
    return shown


def run_job(cfg: GenerateConfig, job: int | Unit) -> dict | int:
    """A job of a run: a model to warm (its obj_id) or a unit (run and stored: `stored_unit_job`)."""
    return warm_job(cfg, job) if isinstance(job, int) else stored_unit_job(cfg, job)


def parallel_jobs(cfg: GenerateConfig, units: list[Unit], shown: dict[Unit, list[int]]) -> list[int | Unit]:
    """The jobs of a parallel run, in the order to hand them out: the models whose grasp candidates the units
    need (once for the whole dataset, in the order the units first need them), then the units, most object
    instances first so that the last to finish are small and the workers end together. A unit needing a
    model a worker is still computing waits for it (`GraspCache.model_arrays`); the output does not depend on order.
    shown: what each unit shows (`load_meshes`)."""
    units = sorted(units, key=lambda u: -len(shown[u]))
    warm = {o: None for u in units for o in shown[u]} if {"grasp", "rearrangement"} & set(cfg.types) else {}
    return [*warm, *units]


def _at(sensor: str | None) -> dict:
    """The "sensor" entry of a manifest row (none for a classic scene)."""
    return {"sensor": sensor} if sensor else {}


def _skip_row(e: FrameSkipped, sensor: str | None = None) -> dict:
    if e.scene_id is None or e.im_id is None:
        return {"frame": e.path, "reason": e.message}
    return {"scene_id": e.scene_id, **_at(sensor), "im_id": e.im_id, "reason": e.message}


def _miss_row(m: FrameMiss) -> dict:
    return {"scene_id": m.scene_id, **_at(m.sensor), "im_id": m.im_id, "reason": m.reason}


def unit_job(cfg: GenerateConfig, unit: Unit) -> dict:
    """Records of one unit (pure given the dataset on disk): {"records": {type: JSONL text}, "side": {...}};
    each type's records in (image, k) order."""
    from bopask.world.resolve import LayoutResolver

    ds = _dataset(str(cfg.root), cfg.dataset_name)
    errs: list[FrameSkipped] = []
    layouts = LayoutResolver(ds, cfg.layout_config()).group_layouts(cfg.split, unit.scene_id, list(unit.frames),
                                                                    unit.sensor, errs)
    name = dataset_name(ds, cfg)
    recs, notes, images, lays, convert = [], [], {}, [], set()
    for lay in layouts:
        recs += layout_records(ds, lay, cfg, notes, _grasp_cache(model_cache_dir(cfg)))
        for v in lay.views:
            if v.frame is not None:
                rel = image_relpath(v, name, v.frame.split, v.frame.scene_id)
                images[rel] = str(v.frame.rgb_path)
                if not v.frame.rgb_8bit:
                    convert.add(rel)
        lays.append({"layout": lay.key, "frames": sorted(v.im_id for v in lay.views), "world_source": lay.world_source})
    recs.sort(key=lambda r: (QA_TYPES.index(r["type"]), r["im_id"], int(r["id"].rsplit("/", 1)[1])))
    shown = {r["image"] for r in recs}  # only images that questions are asked on are placed
    notes = [n | _at(unit.sensor) for n in notes]
    side = {"layouts": lays, "notes": notes, "images": {k: v for k, v in images.items() if k in shown},
            "convert": sorted(convert & shown), "skipped": [_skip_row(e, unit.sensor) for e in errs],
            "frames_with_questions": len({r["im_id"] for r in recs})}
    by_type = {t: "".join(record_line(r) for r in recs if r["type"] == t) for t in QA_TYPES}
    return {"records": by_type, "side": side}


def place_images(out: Path, side: dict, link_images: bool) -> None:
    """Link or copy a unit's images into OUT (as the 8-bit PNG asked on, for a 16/32-bit source)."""
    for rel, src in sorted(side["images"].items()):
        dst = out / rel
        for stale in dst.parent.glob(dst.name + ".tmp*"):  # left by a worker killed while writing it
            stale.unlink(missing_ok=True)
        if rel in side["convert"]:
            if not dst.exists():
                atomic_write_bytes(dst, png_bytes(read_rgb(Path(src))))
        else:
            atomic_copy(Path(src), dst, link=link_images)


def stored_unit_job(cfg: GenerateConfig, unit: Unit) -> dict:
    """Run a unit where the worker is, place its images and store its records (OUT/.units/); returns its
    side results with the record count per type ("counts"), all that travels back to the driver."""
    res = unit_job(cfg, unit)
    side = res["side"] | {"counts": {t: text.count("\n") for t, text in res["records"].items()}}
    place_images(Path(cfg.out), side, cfg.link_images)
    UnitStore(Path(cfg.out)).save(unit.id, side, "".join(res["records"][t] for t in QA_TYPES))
    return side


def _frames(cfg: GenerateConfig) -> list[int] | None:
    """The requested image ids (None: every frame)."""
    return None if cfg.frames is None else list(cfg.frames)


def split_sensors(ds: BopDataset, cfg: GenerateConfig) -> list[str | None]:
    """The sensors the run covers: cfg.sensors (each checked against the split's), or all of the split's
    ([None] for the classic layout)."""
    have = ds.sensors(cfg.split)
    if cfg.sensors is None:
        return have
    unknown = [s for s in cfg.sensors if s not in have]
    if unknown:
        named = [s for s in have if s is not None]
        raise InputError(f"no sensor {', '.join(map(repr, unknown))} in split {cfg.split!r} "
                         f"(have {named or 'none: classic single-camera layout'})", ds.root / cfg.split)
    return [s for s in have if s in cfg.sensors]


def plan_units(ds: BopDataset, cfg: GenerateConfig, scene_ids: list[int]) -> tuple[list[Unit], list[dict], int]:
    """The work units of the run (per scene, per sensor), the frames skipped before any unit runs, and the
    frames requested."""
    from bopask.world.layouts import scene_frame_groups

    units, skipped, requested = [], [], 0
    bad_scenes: list[InputError] = []
    n_tried = 0
    sensors = split_sensors(ds, cfg)
    for s in scene_ids:
        for sensor in ds.scene_sensors(cfg.split, s, sensors):
            n_tried += 1
            errs: list[FrameSkipped] = []
            try:
                sel = ds.select(cfg.split, s, sensor, _frames(cfg))
                ids, bad = sel.im_ids, [_miss_row(m) for m in sel.misses]
                groups = scene_frame_groups(ds, cfg.split, s, cfg.layout_config(), frames=ids, skipped=errs,
                                            sensor=sensor)
            except InputError as e:
                if not cfg.skip_bad_scenes:
                    raise
                bad_scenes.append(e)
                ids = list(cfg.frames) if cfg.frames is not None else _listed_frames(ds, cfg, s, sensor)
                requested += len(ids)
                rows = [{"scene_id": s, **_at(sensor), "im_id": i, "reason": e.line()} for i in ids]
                skipped += rows or [{"scene_id": s, **_at(sensor), "reason": e.line()}]
                continue
            requested += len(ids) + len(bad)
            skipped += bad + [_skip_row(e, sensor) for e in errs]
            units += [Unit(s, tuple(g), sensor) for g in groups]
    # Every scene malformed: nothing to skip to, so it is bad input.
    if bad_scenes and len(bad_scenes) == n_tried:
        raise bad_scenes[0]
    return units, skipped, requested


def objects_without_model(ds: BopDataset, cfg: GenerateConfig, scene_ids: list[int]) -> list[dict]:
    """`{"obj_id", "reason", "frames"}` per object that the requested frames show (in scene_gt) but that has no
    mesh file or no models_info entry, by obj_id; frames: how many frames show it. Scenes that cannot be read
    are left to `plan_units`, which reports them."""
    from bopask.perception.masks import has_model

    frames_of: dict[int, int] = {}
    for s in scene_ids:
        for sensor in ds.scene_sensors(cfg.split, s, split_sensors(ds, cfg)):
            try:
                ids = ds.select(cfg.split, s, sensor, _frames(cfg)).im_ids
                sc = ds.scene(cfg.split, s, sensor)
                sc.load()
            except InputError:
                continue
            for im in ids:
                try:
                    objs = {i.obj_id for i in sc.frame(im).instances}
                except InputError:  # a malformed frame: plan_units skips and reports it
                    continue
                for o in objs:
                    if not has_model(ds.models, o):
                        frames_of[o] = frames_of.get(o, 0) + 1
    models = ds.models
    return [{"obj_id": o, "reason": (f"no mesh file {models.path(o).name} in {models.dir.name}/" if o in models
                                     else f"no entry in {models.dir.name}/models_info.json"), "frames": n}
            for o, n in sorted(frames_of.items())]


def _check_models(ds: BopDataset, cfg: GenerateConfig, lacking: list[dict]) -> None:
    """InputError naming the first missing model file, unless cfg.skip_missing_models."""
    if not lacking or cfg.skip_missing_models:
        return
    first = lacking[0]
    o = first["obj_id"]
    path = ds.models.path(o) if o in ds.models else ds.models.dir / "models_info.json"
    what = "file not found" if o in ds.models else f"no entry for object {o}"
    also = f" (also without a model: {', '.join(str(x['obj_id']) for x in lacking[1:])})" if len(lacking) > 1 else ""
    raise InputError(f"{what}: object {o} is shown in {first['frames']} requested frame(s){also}; add the model, "
                     "or pass --skip-missing-models to leave these objects out of every question", path)


def _listed_frames(ds: BopDataset, cfg: GenerateConfig, scene_id: int, sensor: str | None) -> list[int]:
    """Image ids of a malformed scene as far as they can be read (scene_camera's alone when scene_gt is
    broken, none when scene_camera.json is)."""
    sc = ds.scene(cfg.split, scene_id, sensor)
    try:
        return sc.im_ids
    except InputError:
        try:
            return sc.camera_ids
        except InputError:
            return []


def unit_order(u: Unit) -> tuple:
    """Where a unit's records stand in the output: by scene, sensor and first frame."""
    return (u.scene_id, u.sensor or "", u.frames)


def _typed_lines(store: UnitStore, unit_id: str, counts: dict[str, int]) -> Iterator[tuple[str, str]]:
    """(type, line) of a stored unit's records: its file holds each type's block in QA_TYPES order."""
    lines = store.record_lines(unit_id)
    for t in QA_TYPES:
        for _ in range(counts.get(t, 0)):
            yield t, next(lines)


def summarize_units(sides: Iterable[dict]) -> dict:
    """The manifest's counts, layouts and skips from every unit's side results, in unit order."""
    counts: Counter = Counter()
    layouts, skipped, grouped, with_q = [], [], {}, 0
    for side in sides:
        counts.update(side["counts"])
        layouts += side["layouts"]
        skipped += side["skipped"]
        with_q += side["frames_with_questions"]
        for n in side["notes"]:
            grouped.setdefault((n["type"], n["reason"], n.get("sensor", "")), []).append([n["scene_id"], n["im_id"]])
    skipped_q = [{"type": t, "reason": r, **_at(s), "count": len(fr), "frames": sorted(fr)}
                 for (t, r, s), fr in sorted(grouped.items())]
    return {"counts": {t: counts.get(t, 0) for t in QA_TYPES}, "records": sum(counts.values()), "layouts": layouts,
            "frames_with_questions": with_q, "skipped_questions": skipped_q, "skipped_frames": skipped}


def _versions() -> dict:
    import numpy
    import scipy

    return {"bopask": __version__, "python": platform.python_version(), "numpy": numpy.__version__,
            "scipy": scipy.__version__}


def generate(cfg: GenerateConfig) -> dict:
    """Write the dataset of `cfg` under cfg.out and return its manifest (also OUT/manifest.json)."""
    t0 = time.perf_counter()
    if Path(cfg.out).exists() and not Path(cfg.out).is_dir():
        raise InputError("output exists and is not a folder", cfg.out)
    _dataset.cache_clear()  # read the tree as it is now; forked workers inherit what this run parses
    _grasp_cache.cache_clear()
    ds = _dataset(str(cfg.root), cfg.dataset_name)
    if not ds.has_models:
        raise InputError("no models/models_info.json: generate needs the object models", ds.root / "models")
    _ = ds.models  # a malformed models_info.json is bad input for the whole dataset
    scene_ids = list(cfg.scenes) if cfg.scenes is not None else ds.scene_ids(cfg.split)
    if not scene_ids:
        raise InputError("split holds no scene folder (six digits)", ds.root / cfg.split)
    for s in scene_ids:
        ds.scene(cfg.split, s)  # raises InputError naming the valid scenes
    # Planned before OUT is touched, so bad input leaves no output folder behind.
    lacking = objects_without_model(ds, cfg, scene_ids)
    _check_models(ds, cfg, lacking)
    units, skipped, requested = plan_units(ds, cfg, scene_ids)
    shown = load_meshes(ds, cfg, units)
    out = Path(cfg.out)
    fresh = not out.exists()
    try:
        return _write(ds, cfg, shown, skipped, requested, scene_ids, lacking, t0)
    except InputError:
        # Bad input found only while units ran: a run that created OUT leaves none of it behind.
        if fresh:
            shutil.rmtree(out, ignore_errors=True)
        raise


def _write(ds: BopDataset, cfg: GenerateConfig, shown: dict[Unit, list[int]], skipped: list[dict], requested: int,
           scene_ids: list[int], lacking: list[dict], t0: float) -> dict:
    """Run the units (the keys of `shown`, with what each shows) not stored yet, assemble OUT and write its
    manifest; returns the manifest. lacking: the objects left out for want of a model (`objects_without_model`)."""
    units = list(shown)
    out = Path(cfg.out)
    store = UnitStore(out)
    h = config_hash(cfg)
    stamp = store.dir / "config_hash.txt"
    if cfg.overwrite:
        shutil.rmtree(model_cache_dir(cfg), ignore_errors=True)  # start over: the model cache too
    if cfg.overwrite or (store.dir.is_dir() and (not stamp.is_file() or stamp.read_text().strip() != h)):
        store.clear()  # units of another configuration cannot be reused
    store.sweep_temporaries()
    atomic_write_text(stamp, h + "\n")
    units.sort(key=unit_order)
    todo = [u for u in units if not store.is_done(u.id)]
    engine = EngineConfig(cfg.engine, cfg.workers, cfg.address, preload=_UNIT_MODULES)
    n_todo = sum(len(u.frames) for u in todo)
    parallel = (engine.engine == "ray" or engine.workers > 1) and len(todo) > 1
    jobs: list[int | Unit] = parallel_jobs(cfg, todo, shown) if parallel else list(todo)
    state = store.dir / "shards.json"
    writer = ShardWriter(out / "qa", state, cfg.shard_size, QA_TYPES, read_state(state))
    emit = _Emitter(store, units, writer)
    try:
        with open_engine(engine) as run:
            results = run(partial(run_job, cfg), jobs)  # workers start here, before the progress bar's thread
            with Progress(n_todo, "generate", "frame", enabled=cfg.progress) as bar:
                emit.drain()  # units stored by an earlier run
                for i, side in results:
                    if isinstance(u := jobs[i], Unit):
                        emit.done(u, side)
                        bar.update(len(u.frames))
            retried = getattr(run, "retried", 0)
        emit.drain()
        shards = writer.finish(len(units))
    finally:
        writer.close()
    summary = summarize_units(store.load(u.id) for u in units)
    skipped += summary["skipped_frames"]
    elapsed = time.perf_counter() - t0
    n_frames = sum(len(u.frames) for u in units)
    manifest = {
        "tool": "bopask generate", "version": __version__, "versions": _versions(),
        "config": cfg.to_json(), "config_hash": h,
        "seeds": {"seed": cfg.seed, "per_question": "numpy SeedSequence([seed, crc32('dataset/split/scene/im/type')])",
                  "per_path": "SeedSequence([seed, crc32('layout key/i/j')])", "layouts": cfg.seed},
        "source": {"root": str(cfg.root), "dataset": dataset_name(ds, cfg), "split": cfg.split, "scenes": scene_ids,
                   "sensors": sorted({u.sensor for u in units if u.sensor}), "frames_requested": requested},
        "counts": summary["counts"], "records": summary["records"],
        "frames_with_questions": summary["frames_with_questions"],
        "files": {t: [e["file"] for e in shards if e["type"] == t] for t in QA_TYPES},
        "shards": shards,
        "layouts": summary["layouts"],
        "skipped": {"frames": sorted(skipped, key=lambda r: (r.get("scene_id", -1), r.get("sensor", ""),
                                                             r.get("im_id", -1))),
                    "questions": summary["skipped_questions"], "objects": lacking},
        # The one part that differs between runs: how this run went.
        "run": {"engine": cfg.engine, "workers": cfg.workers, "units": len(units), "units_computed": len(todo),
                "units_resumed": len(units) - len(todo), "units_retried": retried, "frames": n_frames, "layouts": len(summary["layouts"]),
                "records": summary["records"], "records_per_type": summary["counts"],
                "frames_skipped": len(skipped), "seconds": round(elapsed, 3),
                "frames_per_s": round(n_frames / elapsed, 3) if elapsed > 0 else None,
                "records_per_s": round(summary["records"] / elapsed, 3) if elapsed > 0 else None},
    }
    atomic_write_text(out / "manifest.json", json.dumps(manifest, indent=1) + "\n")
    for u in units:  # every record is in its shard now
        store.drop_records(u.id)
    return manifest


class _Emitter:
    """Hands stored units to the shard writer in unit order, each as soon as every unit before it is stored;
    a unit done out of order waits on disk (OUT/.units), not in memory."""

    def __init__(self, store: UnitStore, units: list[Unit], writer: ShardWriter) -> None:
        self.store, self.units, self.writer = store, units, writer
        self.ordinal = {u: i for i, u in enumerate(units)}
        self.next = writer.resume_from()
        self.counts: dict[int, dict[str, int]] = {}  # record counts of units done ahead of `next`

    def done(self, unit: Unit, side: dict) -> None:
        """A unit just stored by a worker (side: its side results, with "counts")."""
        self.counts[self.ordinal[unit]] = side["counts"]
        self.drain()

    def drain(self) -> None:
        """Emit every unit from `next` on that is stored, stopping at the first that is not."""
        while self.next < len(self.units):
            i, u = self.next, self.units[self.next]
            counts = self.counts.pop(i, None)
            if counts is None:
                if not self.store.is_done(u.id):
                    return
                counts = self.store.load(u.id)["counts"]
            self.writer.add_unit(i, _typed_lines(self.store, u.id, counts))
            self.next += 1
