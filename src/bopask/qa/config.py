"""`GenerateConfig` = `OutputConfig` (what `generate` writes: hashed whole, with the tool version, to decide
which stored units a resume reuses) + `RunConfig` (how it runs: never hashed); the manifest records both."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, replace
from functools import partial
from pathlib import Path
from typing import Literal, get_args

from bopask.answers.formats import QA_TYPES
from bopask.config import argument, comma_list, option, text_or_none
from bopask.errors import InputError
from bopask.relations.spatial import RelationConfig

Coords = Literal["pixel", "normalized"]
COORDS: tuple[str, ...] = get_args(Coords)
Engine = Literal["local", "ray"]
ENGINES: tuple[str, ...] = get_args(Engine)


def parse_ids(text: str, what: str) -> tuple[int, ...] | None:
    """'1,2,5-7' → (1, 2, 5, 6, 7); '' → None (all). what: the option's name, for the error."""
    if not text:
        return None
    out: list[int] = []
    try:
        for part in text.split(","):
            a, _, b = part.strip().partition("-")
            out += range(int(a), int(b) + 1) if b else [int(a)]
    except ValueError:
        raise InputError(f"--{what} must be ids like 1,2,5-7, got {text!r}") from None
    return tuple(sorted(set(out)))


def sensor_names(text: str) -> tuple[str, ...] | None:
    """'photoneo, cam1' → ('cam1', 'photoneo'); '' → None (every sensor)."""
    return tuple(sorted(set(comma_list(text)))) or None


def type_names(text: str) -> tuple[str, ...]:
    """'pose, grasp' → ('pose', 'grasp'); '' → every type."""
    return comma_list(text) or QA_TYPES


@dataclass(frozen=True)
class OutputConfig:
    """The options that decide what `generate` writes: every field is hashed (`qa.generate.config_hash`)."""

    root: Path = argument("BOP dataset root (models/ and split folders)", default=Path("."))
    split: str = option("test", "split folder, e.g. test, val, train_pbr")
    scenes: tuple[int, ...] | None = option(None, "scene ids, e.g. 1,2,5-7 (default: all)",
                                            parse=partial(parse_ids, what="scenes"))
    frames: tuple[int, ...] | None = option(None, "image ids (default: all)", parse=partial(parse_ids, what="frames"))
    # multi-sensor splits (rgb_{sensor}/, ...): None = every sensor
    sensors: tuple[str, ...] | None = option(None, "multi-sensor splits: comma-separated sensors, e.g. "
                                             "cam1,photoneo (default: all)", parse=sensor_names)
    seed: int = option(0, "seed of sampling and wording: same seed, same bytes")
    coords: Coords = option("pixel", "pixel | normalized")
    # None: the root folder's name
    dataset_name: str | None = option(None, "lmo, lm, ycbv, hope, tless, handal, ...", parse=text_or_none)
    # user JSON {"<obj_id>": ["name", "phrase", ...]} overriding the tables
    descriptions: Path | None = option(None, 'JSON {"<obj_id>": ["name", ...]}')
    types: tuple[str, ...] = option(QA_TYPES, "comma-separated subset of the six types", parse=type_names)
    max_pose: int = 8  # questions per frame and type
    max_grasp: int = 4
    max_trajectory: int = 2
    max_rearrangement: int = 2
    max_spatial: int = 6
    max_depth: int = 4
    # Pose answers under the GT pose (SPEC); True: a symmetric object's canonical equivalent pose instead.
    pose_canonical_symmetry: bool = False
    grasp_top_k: int = 5  # best grasps tried per object, the first whose points lie in the image is asked
    relations: RelationConfig = field(default_factory=RelationConfig)
    use_given_world: bool = True  # cam_R_w2c/cam_t_w2c where the dataset gives them, else estimated
    layout_tol_m: float = 0.01  # frames whose objects moved more than this start a new layout [m]
    # OpenAI-compatible endpoint (…/v1) for the optional paraphraser
    llm_url: str | None = option(None, "OpenAI-compatible API base for paraphrasing", parse=text_or_none)
    llm_model: str = option("gpt-4o-mini", "model name sent to --llm-url")
    # the last shard of a type holds fewer
    shard_size: int = option(100_000, "records per qa/<type>-NNNNN.jsonl shard")
    skip_bad_scenes: bool = True  # a scene whose files are malformed is skipped and reported, not fatal
    # An object the frames show without a model (mesh file or models_info entry) is bad input, unless this
    # is set: then it is left out of every question and the manifest lists it (`skipped.objects`).
    skip_missing_models: bool = option(False, "leave objects without a model file out of every question "
                                       "(listed in manifest.json) instead of stopping")

    def __post_init__(self) -> None:
        if self.coords not in COORDS:
            raise InputError(f"coords must be pixel or normalized, got {self.coords!r}")
        bad = [t for t in self.types if t not in QA_TYPES]
        if bad:
            raise InputError(f"--types: unknown {bad}; choose from {', '.join(QA_TYPES)}")
        if self.shard_size < 1:
            raise InputError(f"--shard-size must be at least 1, got {self.shard_size}")
        if self.descriptions is not None and not Path(self.descriptions).is_file():
            raise InputError("descriptions file not found", self.descriptions)

    def layout_config(self):  # -> bopask.world.layouts.LayoutConfig (imported late: it pulls open3d)
        """How `generate` groups frames into layouts and gives them their world frame."""
        from bopask.world.layouts import LayoutConfig

        return LayoutConfig(tol_m=self.layout_tol_m, use_given_world=self.use_given_world, seed=self.seed)

    def to_json(self) -> dict:
        """JSON form (paths as strings) of every field of the dataclass called on: the manifest's `config`
        for a `GenerateConfig`, the hashed part for an `OutputConfig`."""
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, Path):
                d[k] = str(v)
            elif isinstance(v, tuple):
                d[k] = list(v)
        return d


@dataclass(frozen=True)
class RunConfig:
    """How `generate` runs: where, on what, with what display; none of it changes the bytes written."""

    out: Path = option(Path("qa_out"), "output folder (self-contained dataset)", required=True)
    # on-disk cache of paraphrases
    llm_cache: Path | None = option(None, "folder of cached paraphrases, shareable between runs (default "
                                    "OUT/llm_cache)")
    link_images: bool = True  # hard-link images into OUT when the filesystem allows, else copy
    progress: bool = option(True, "no progress bar on stderr", flag="--no-progress")
    # how units run: a local process pool, or Ray; workers: 1 = in this process
    workers: int = option(1, "worker processes (local) or CPUs (ray)")
    engine: Engine = option("local", "local | ray")
    # None starts a local Ray instance
    address: str | None = option(None, "Ray cluster address (default: a local Ray)", parse=text_or_none)
    overwrite: bool = option(False, "drop stored units and start over")

    def __post_init__(self) -> None:
        if self.engine not in ENGINES:
            raise InputError(f"engine must be local or ray, got {self.engine!r}")
        if self.workers < 1:
            raise InputError(f"workers must be at least 1, got {self.workers}")
        if self.llm_cache is not None and Path(self.llm_cache).exists() and not Path(self.llm_cache).is_dir():
            raise InputError("--llm-cache must be a folder", self.llm_cache)


@dataclass(frozen=True)
class GenerateConfig(RunConfig, OutputConfig):
    """Options of `bopask generate` (and of `ask`, which uses the same builders): an `OutputConfig` and a
    `RunConfig` in one flat dataclass."""

    def __post_init__(self) -> None:
        OutputConfig.__post_init__(self)
        RunConfig.__post_init__(self)

    def output_config(self) -> OutputConfig:
        """The part that decides what is written."""
        return OutputConfig(**{f.name: getattr(self, f.name) for f in fields(OutputConfig)})

    def run_config(self) -> RunConfig:
        """The part that decides only how the run goes."""
        return RunConfig(**{f.name: getattr(self, f.name) for f in fields(RunConfig)})


@dataclass(frozen=True)
class AskConfig:
    """What `ask` reads (a capture folder), where it writes (None: nowhere) and the question options: seed,
    coords and descriptions here, the others from `qa` (default: generate's)."""

    capture: Path = argument("capture folder (camera.json, rgb, depth, mask.png, labels.json)")
    # write OUT/qa/*.jsonl, the image and a manifest; None: only return records
    out: Path | None = option(None, "write a dataset folder like `generate` does")
    qa: GenerateConfig | None = None
    seed: int = option(0, "seed of the world-frame RANSAC, grasp sampling and wording")
    coords: Coords = option("pixel", "pixel | normalized")
    descriptions: Path | None = option(None, 'JSON {"<instance id>": ["name", ...]}')

    def __post_init__(self) -> None:
        if self.coords not in COORDS:
            raise InputError(f"--coords must be pixel or normalized, got {self.coords!r}")
        if self.out is not None and Path(self.out).exists() and not Path(self.out).is_dir():
            raise InputError("output exists and is not a folder", self.out)
        self.question_config()  # the question options check themselves

    def question_config(self) -> GenerateConfig:
        """The options the record builders read, as `generate` would hold them for this capture."""
        base = self.qa if self.qa is not None else GenerateConfig(dataset_name="capture", progress=False)
        return replace(base, root=self.capture, out=self.out or Path("."), seed=self.seed, coords=self.coords,
                       descriptions=self.descriptions, dataset_name=base.dataset_name or "capture")
