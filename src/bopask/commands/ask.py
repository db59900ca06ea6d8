"""`bopask ask CAPTURE`: pose, grasp, trajectory, rearrangement, spatial and depth questions for one capture."""

from __future__ import annotations

import json
import sys
from typing import Any

from bopask.app import app, config_command
from bopask.qa.config import AskConfig


def _run(cfg: AskConfig) -> dict[str, Any]:
    from bopask.qa.ask import ask

    return {"records": ask(cfg)}


def _show(res: dict[str, Any], _cfg: object) -> None:
    for r in res["records"]:
        sys.stdout.write(json.dumps(r) + "\n")


config_command(app, "ask", AskConfig, _run, _show, json_help='print {"records": [...]} as one JSON object',
               help="Ask the six question types about a capture; prints the records as JSON lines (or one JSON "
                    "object).")
