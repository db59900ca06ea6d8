"""`score(cfg)`: SPEC's BOP-Ask metrics of a predictions file against a dataset, callable from Python
(`bopask score` is its command line)."""

from __future__ import annotations

from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bopask.config import argument, option
from bopask.errors import InputError


@dataclass(frozen=True)
class ScoreConfig:
    """What `bopask score` scores: a predictions file against dataset qa, in a coordinate dialect (None: as asked)."""

    predictions: Path = argument('JSONL of {"id", "prediction"} lines')
    qa: Path = option(help="dataset written by `bopask generate` (holds qa/*.jsonl)")
    coords: str | None = option(None, "coordinate dialect of the answers (default: as each question asks): "
                                "pixel, normalized, per-mille, percent, or a -yx variant")
    per_sample: Path | None = option(None, "write one JSONL line per scored answer")
    by: str | None = option(None, "also break the scores down by scene or dataset")

    def __post_init__(self) -> None:
        from bopask.answers.dialects import DIALECTS
        from bopask.score.scorer import BY_KEYS

        if self.coords is not None and self.coords not in DIALECTS:
            raise InputError(f"unknown --coords {self.coords!r}; choose one of: {', '.join(DIALECTS)}")
        if self.by is not None and self.by not in BY_KEYS:
            raise InputError(f"unknown --by {self.by!r}; choose one of: {', '.join(BY_KEYS)}")
        if self.per_sample is not None and self.per_sample.resolve() == self.predictions.resolve():
            raise InputError("--per-sample would overwrite the predictions it scores; give another file",
                             self.per_sample)


def score(cfg: ScoreConfig) -> dict[str, Any]:
    """Score a predictions file against the records of dataset `cfg.qa`; writes `--per-sample` if asked."""
    from bopask.answers.records import iter_records, jsonl_writer, read_predictions
    from bopask.score.scorer import score_predictions, summarize

    preds, stats = read_predictions(cfg.predictions)
    with ExitStack() as stack:  # the per-sample file is written as chunks are scored, renamed into place at the end
        sink = None if cfg.per_sample is None else stack.enter_context(jsonl_writer(cfg.per_sample))
        scored = score_predictions(iter_records(cfg.qa), preds, cfg.coords, None if sink is None else sink.write)
        if preds and scored.unknown_ids == len(preds):
            raise InputError(f"none of its {len(preds)} prediction ids is a record of {cfg.qa} (e.g. "
                             f"{next(iter(preds))!r}): predictions of another dataset?", cfg.predictions)
    res = summarize(scored, cfg.by)
    res["overall"].update(malformed_lines=stats["malformed"], duplicate_ids=stats["duplicates"])
    res["coords"] = cfg.coords or "as asked"
    res["predictions"] = str(cfg.predictions)
    res["qa"] = str(cfg.qa)
    if cfg.per_sample is not None:
        res["per_sample"] = str(cfg.per_sample)
    return res
