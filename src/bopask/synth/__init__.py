"""`bopask synth`: procedural table-top grocery scenes in BOP format (see `generate.py` for the tree).

`synth(SynthConfig(out, scenes, frames, objects, seed, ...)) -> Path` writes the tree; the object
catalogue is `catalogue.CATALOGUE` (obj_id = index + 1) and its names and descriptions are written to
`models/objects.json` (format in `models_info.py`).
"""

from bopask.synth.generate import SynthConfig, synth

__all__ = ["SynthConfig", "synth"]
