"""The functions behind `bopask simulate grasps|predictions|shopping`, `verify` and `generate --verify-sim`,
each on its config (`sim/run_config.py`)."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from bopask.io.bop import BopDataset
from bopask.progress import Progress
from bopask.qa.generate import generate
from bopask.score.run import ScoreConfig, score
from bopask.sim.answers import EXECUTED_TYPES, execute_answers, read_jsonl, read_manifest, summarize_answers
from bopask.sim.arm import require_arm
from bopask.sim.config import ArmKind, SimConfig
from bopask.sim.evaluate import dataset_layouts, layout_outcomes, summarize
from bopask.sim.run_config import (
    SimulateGraspsConfig,
    SimulatePredictionsConfig,
    SimulateShoppingConfig,
    VerifiedGenerateConfig,
    VerifyConfig,
)
from bopask.sim.shopping import run_shopping, summarize_shopping
from bopask.sim.verify import verify_dataset


def check_arm(arm: ArmKind) -> None:
    """InputError unless the --arm choice is usable here (before any work is done)."""
    if arm != "none":
        require_arm(arm)


def _config_json(cfg: object) -> dict:
    return {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(cfg).items()}


def simulate_grasps(cfg: SimulateGraspsConfig) -> dict:
    """SPEC figures over the split: top-1, top-5 and random-antipodal-baseline grasp success rates, and
    the arm's reachability (see `bopask.sim.evaluate.summarize`)."""
    check_arm(cfg.arm)
    outcomes = []
    ds = BopDataset(cfg.root)
    n_scenes = len(ds.scene_ids(cfg.split)) if cfg.split in ds.splits() else None  # a bad split: raised below
    with Progress(n_scenes, "simulate grasps", "scene", enabled=cfg.progress) as bar:
        for k, layout in enumerate(dataset_layouts(cfg.root, cfg.split, cfg.seed)):
            if cfg.max_objects is not None and len(outcomes) >= cfg.max_objects:
                break
            outcomes += layout_outcomes(layout, SimConfig(arm=cfg.arm), seed=cfg.seed + k)
            bar.update()
    res = summarize(outcomes)
    if cfg.out is not None:
        cfg.out.mkdir(parents=True, exist_ok=True)
        (cfg.out / "objects.jsonl").write_text("".join(json.dumps(o.to_json()) + "\n" for o in outcomes))
        (cfg.out / "summary.json").write_text(json.dumps(res | {"config": _config_json(cfg)}, indent=1) + "\n")
    return res


def simulate_predictions(cfg: SimulatePredictionsConfig) -> dict:
    """Robot success rate of a model's grasp and trajectory answers, lifted to 3D and run in MuJoCo on
    the scenes the questions were asked on; per-record outcomes in cfg.per_sample when given."""
    check_arm(cfg.arm)
    answers = {str(p.get("id")): p.get("prediction") for p in read_jsonl(cfg.predictions) if isinstance(p, dict)}
    outcomes = execute_answers(cfg.out, answers, cfg.bop_root, SimConfig(arm=cfg.arm), reference=cfg.reference,
                               progress=cfg.progress)
    if cfg.per_sample is not None:
        cfg.per_sample.parent.mkdir(parents=True, exist_ok=True)
        cfg.per_sample.write_text("".join(json.dumps(o.to_json()) + "\n" for o in outcomes))
    res = summarize_answers(outcomes)
    # The same answers' 2D scores beside their executed outcomes (of the executed records only).
    scored = score(ScoreConfig(cfg.predictions, cfg.out))["types"]
    for t in EXECUTED_TYPES:
        if t in scored:
            res[t]["scores_2d"] = {k: v for k, v in scored[t].items() if k not in ("n", "invalid", "missing")}
    return res


def simulate_shopping(cfg: SimulateShoppingConfig) -> dict:
    """Pick-and-place success of the shopping scenario: shelves → basket → goal area, per item."""
    check_arm(cfg.arm)
    outcomes = []
    with Progress(cfg.episodes, "simulate shopping", "episode") as bar:
        for e in range(cfg.episodes):
            outcomes += run_shopping(cfg.seed + e, cfg.items, SimConfig(arm=cfg.arm))
            bar.update()
    return summarize_shopping(outcomes) | {"episodes": cfg.episodes, "seed": cfg.seed}


def verify(cfg: VerifyConfig) -> dict:
    """Execute each grasp and trajectory record's planned target and written answer on the scene it was
    asked on; drop (or mark) the records where either fails; the summary lands in OUT/manifest.json."""
    return verify_dataset(cfg.out, cfg.bop_root, cfg.mark, cfg.progress)


def print_summary(res: dict) -> None:
    """One line per executed type: records checked, dropped, and why."""
    from rich.console import Console

    con = Console(stderr=True)
    for t in ("grasp", "trajectory"):
        r = res[t]
        why = ", ".join(f"{k} {n}" for k, n in r["reasons"].items())
        con.print(f"verify {t}: {r['checked']} checked, {r['dropped']} fail ({r['dropped_share']:.1%})"
                  + (f": {why}" if why else "") + ("; marked, kept" if res["mode"] == "mark" else "; dropped"))


def generate_verified(cfg: VerifiedGenerateConfig) -> dict:
    """`qa.generate.generate`, then `verify` when asked; returns the manifest (with its `verification`)."""
    m = generate(cfg.generate)
    if not cfg.verify_sim:
        return m
    verify(VerifyConfig(cfg.generate.out, progress=cfg.generate.progress))
    return read_manifest(cfg.generate.out)  # as verification rewrote it
