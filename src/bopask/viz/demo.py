"""`demo(DemoConfig())` (`bopask demo`): the whole pipeline on a built-in synthetic scene, ending with the
HTML report."""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

from bopask.config import option


@dataclass(frozen=True)
class DemoConfig:
    """out: folder for everything the demo writes (replaced when it holds an earlier demo)."""

    out: Path = option(Path("out/demo"), "folder for the demo's outputs")
    seed: int = option(1, "seed of the synthetic scene and the dataset")
    scenes: int = 1
    frames: int = 3
    objects: int = 6
    workers: int = 1


def demo(cfg: DemoConfig) -> dict[str, Path]:
    """synth → generate → a noisy-oracle baseline → report (scored by the caller). Returns the paths written."""
    from bopask.predict.baseline import BaselineConfig, baseline
    from bopask.qa.config import GenerateConfig
    from bopask.qa.generate import generate
    from bopask.synth import SynthConfig, synth
    from bopask.viz.report import ReportConfig, write_report

    out = Path(cfg.out)
    if (out / "demo.done").is_file():
        shutil.rmtree(out)
    data = synth(SynthConfig(out=out / "synth", scenes=cfg.scenes, frames=cfg.frames, objects=cfg.objects,
                             seed=cfg.seed, depth_noise_m=0.001))
    qa = out / "dataset"
    generate(GenerateConfig(root=data, split="test", out=qa, seed=cfg.seed, dataset_name="synth", workers=cfg.workers))
    preds = out / "predictions_noisy_oracle.jsonl"
    baseline(BaselineConfig(qa=qa, kind="noisy-oracle", out=preds, seed=cfg.seed))
    report = write_report(ReportConfig(out=qa, predictions=preds, seed=cfg.seed))
    (out / "demo.done").write_text("ok\n")
    return {"synthetic dataset": data, "question-answer dataset": qa, "predictions": preds, "report": report}


def next_steps(paths: dict[str, Path]) -> list[str]:
    """What to do after the demo: open the report, then run on a BOP dataset or a capture of one's own."""
    qa = paths["question-answer dataset"]
    return [f"open the report: {paths['report']}",
            "your BOP dataset: bopask info ROOT; bopask generate ROOT --split test --out OUT",
            "your RGB-D capture (docs/capture.md): bopask ask CAPTURE",
            f"a model: bopask predict {qa} --endpoint URL --model NAME; then bopask score",
            "formats, record fields and metrics: docs/"]
