"""`bopask synth`: procedural table-top grocery scenes in BOP format (see `generate.py` for the tree).

`synth(SynthConfig(out, scenes, frames, objects, seed, ...)) -> Path` writes the tree; the object
catalogue is `catalogue.CATALOGUE` (obj_id = index + 1) and its names and descriptions are written to
`models/objects.json` (format in `models_info.py`).
"""

from typing import Any

from bopask.synth.config import SynthConfig

__all__ = ["SynthConfig", "synth"]


def __getattr__(name: str) -> Any:
    """`synth` on first use: its module pulls trimesh and the renderer, which `bopask --help` does without."""
    if name == "synth":
        from bopask.synth.generate import synth

        return synth
    raise AttributeError(name)
