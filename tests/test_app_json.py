"""`--json` output is strict JSON: NaN and ±inf (a pixel behind the camera) become null."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bopask.app import emit_json
from bopask.geometry import project


def test_emit_json_writes_null_for_non_finite_numbers(capsys: pytest.CaptureFixture[str]) -> None:
    K = np.array([[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]])
    uv = project(np.array([[0.1, 0.0, 1.0], [0.0, 0.0, -1.0]]), K)  # the second point is behind the camera
    emit_json({"path_2d": uv.tolist(), "t": (np.float64(np.inf), -np.inf, 1.5), "n": 3, "ok": True, "s": "NaN"})
    out = capsys.readouterr().out
    assert out.endswith("\n") and out.count("\n") == 1
    strict = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert strict == {"path_2d": [[370.0, 240.0], [None, None]], "t": [None, None, 1.5], "n": 3, "ok": True,
                      "s": "NaN"}
