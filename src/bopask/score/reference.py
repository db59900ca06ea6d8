"""Published BOP-Ask-core results (`published_results.json`, with its source note) to print beside a score."""

from __future__ import annotations

import json
from importlib import resources
from typing import Any


def published_results() -> dict[str, Any]:
    """The table: `test_set`, `label`, `source`, `caveats`, `metrics` ("type.metric" → column title) and
    `models` (name → {"type.metric": value}); figures not known are absent, never filled in."""
    text = resources.files("bopask.score").joinpath("published_results.json").read_text(encoding="utf-8")
    return json.loads(text)
