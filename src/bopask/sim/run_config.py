"""The configs of `bopask simulate grasps|predictions|shopping`, `verify` and `generate --verify-sim`
(the functions are in `sim/run.py`): each command's options are declared once, here, and validated in
`__post_init__`, so a Python caller gets the CLI's InputError. Light to import, for the command line."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from bopask.config import argument, option
from bopask.errors import InputError
from bopask.qa.config import GenerateConfig
from bopask.sim.config import ArmKind, SimConfig

ARM_HELP = ("none: the floating Franka hand; mink|komo: the hand on a Panda arm, joint paths by IK (mink) or KOMO "
            "(needs pybullet; komo: robotic)")


@dataclass(frozen=True)
class SimulateGraspsConfig:
    """What `bopask simulate grasps` tries: the planner's grasps on every object of a BOP split."""

    root: Path = argument("BOP dataset root (holds models/ and the split)")
    split: str = option("test", "split folder")
    # writes objects.jsonl (one trial record per object) and summary.json
    out: Path | None = option(None, "folder for objects.jsonl and summary.json")
    # whole layouts are kept
    max_objects: int | None = option(None, "stop after about this many")
    seed: int = option(0, "seed of the baseline's random grasps")
    # none: floating hand; mink: a Panda arm driven by IK (komo: by KOMO, needs robotic)
    arm: ArmKind = option("none", ARM_HELP)
    progress: bool = True  # progress on stderr, per scene

    def __post_init__(self) -> None:
        SimConfig(arm=self.arm)  # the choice is known (whether it is usable here: when the scene is built)


@dataclass(frozen=True)
class SimulatePredictionsConfig:
    """What `bopask simulate predictions` executes: a model's grasp and trajectory answers on dataset `out`."""

    out: Path = argument("dataset folder written by `bopask generate`")
    predictions: Path = option(help="JSONL of {id, prediction}")
    bop_root: Path | None = option(None, "source BOP root")  # default: the manifest's source.root
    # also execute each record's own target (the planned grasp or path)
    reference: bool = option(False, "also execute the planned targets, for comparison")
    arm: ArmKind = option("none", ARM_HELP)
    # JSONL, one line per executed record: id, type, lifted 3D answer, outcome, reason
    per_sample: Path | None = option(None, "JSONL of each record's lifted answer and outcome")
    progress: bool = option(True, "no progress bar on stderr", flag="--no-progress")

    def __post_init__(self) -> None:
        if self.per_sample is not None and Path(self.per_sample).resolve() == Path(self.predictions).resolve():
            raise InputError("--per-sample would overwrite the predictions it executes; give another file",
                             self.per_sample)
        SimConfig(arm=self.arm)  # the choice is known (whether it is usable here: when the scene is built)


@dataclass(frozen=True)
class SimulateShoppingConfig:
    """What `bopask simulate shopping` runs: episodes of the shopping scenario."""

    seed: int = option(0, "seed of the items and their shelves")  # episode e uses seed + e
    # 1–4: a bottle, a flat item, another, a second bottle
    items: int = option(3, "items per episode (1–4)")
    episodes: int = option(1, "episodes, seeds seed, seed + 1, ...")
    arm: ArmKind = option("none", ARM_HELP)

    def __post_init__(self) -> None:
        if not 1 <= self.items <= 4:
            raise InputError(f"--items must be 1–4, got {self.items}")
        if self.episodes < 1:
            raise InputError(f"--episodes must be at least 1, got {self.episodes}")
        SimConfig(arm=self.arm)  # the choice is known (whether it is usable here: when the scene is built)


@dataclass(frozen=True)
class VerifyConfig:
    """What `bopask verify` checks: dataset OUT (written by `generate`), its BOP source."""

    out: Path = argument("dataset folder written by `bopask generate`")
    bop_root: Path | None = option(None, "source BOP root")  # default: the manifest's source.root
    # keep every record, marked with target.executed, instead of dropping failures
    mark: bool = option(False, "keep failing records, marked in target.executed")
    progress: bool = option(True, "no progress bar on stderr", flag="--no-progress")


@dataclass(frozen=True)
class VerifiedGenerateConfig:
    """What `bopask generate` does: write the dataset, then (verify_sim) keep only the grasp and trajectory
    records that execute, as `bopask verify` would."""

    generate: GenerateConfig = option(help="the dataset to write")
    verify_sim: bool = option(False, "then keep only grasp/trajectory records that execute (bopask verify)")
