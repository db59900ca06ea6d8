"""`bopask export OUT --format llava|sharegpt|hf|lmms-eval|bop-ask-eval [--coords DIALECT] [--style paper|list]`."""

from __future__ import annotations

import sys
from typing import Any

from bopask.app import app, config_command
from bopask.export.export import ExportConfig, export


def _show(info: dict[str, Any], _cfg: object) -> None:
    sys.stderr.write(f"wrote {info['format']} ({info['coords']}, {info['style']}) to {info['dest']}: "
                     + ", ".join(f"{k} {n}" for k, n in info["counts"].items()) + "\n")
    for name, path in info["files"].items():
        sys.stderr.write(f"  {name}: {path}\n")
    for line in info.get("notes", []):
        sys.stderr.write(f"bopask: note: {line}\n")


config_command(app, "export", ExportConfig, export, _show,
               help="Export the dataset for LLaVA, ShareGPT/Qwen-VL or Hugging Face trainers (split by scene), or as "
                    "an lmms-eval task folder or BOP-Ask's evaluation layout (every record a test question).")
