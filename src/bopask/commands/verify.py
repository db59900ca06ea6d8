"""`bopask verify OUT`: keep only the grasp and trajectory records whose labels execute in MuJoCo."""

from __future__ import annotations

from typing import Any

from bopask.app import app, config_command
from bopask.sim.run_config import VerifyConfig


def _show(res: dict[str, Any], _cfg: VerifyConfig) -> None:
    from bopask.sim.run import print_summary

    print_summary(res)


config_command(app, "verify", VerifyConfig, "bopask.sim.run:verify", _show, json_help="print the summary as one JSON object",
               help="Execute the dataset's grasp and trajectory labels in MuJoCo; drop (or mark) those that fail.")
