"""`SynthConfig`: what `bopask synth` writes (its options, declared once; light to import for the CLI)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bopask.config import argument, option
from bopask.errors import InputError


@dataclass(frozen=True)
class SynthConfig:
    """What `bopask synth` writes: counts, seed, image size [px], depth noise σ [m], split name."""

    out: Path = argument("output folder (the BOP dataset root)")
    scenes: int = option(2, "number of scenes (object arrangements)")
    frames: int = option(3, "camera views per scene")
    objects: int = option(6, "object instances per scene")
    seed: int = option(0, "random seed: the same seed writes the same bytes")
    width: int = option(640, "image width [px]")
    height: int = option(480, "image height [px]")
    depth_noise_m: float = option(0.0, "σ of Gaussian depth noise [mm]", flag="--noise-mm", scale=1e-3)
    split: str = option("test", "split folder name")
    clutter: float = option(0.5, "fraction of scenes packed tightly (0–1)")  # 5–15 mm gaps, a box hemmed in

    def is_cluttered(self, scene_id: int) -> bool:
        """Whether scene `scene_id` is packed tightly (the fraction `clutter`, spread evenly over the ids)."""
        return int(np.floor((scene_id + 1) * self.clutter)) > int(np.floor(scene_id * self.clutter))

    def __post_init__(self) -> None:
        """Raise InputError naming the bad option."""
        for name in ("scenes", "frames", "objects"):
            if getattr(self, name) < 1:
                raise InputError(f"--{name} must be at least 1, got {getattr(self, name)}")
        if self.width < 16 or self.height < 16:
            raise InputError(f"image size must be at least 16x16 px, got {self.width}x{self.height}")
        if not (np.isfinite(self.depth_noise_m) and self.depth_noise_m >= 0):
            raise InputError(f"--noise-mm must be finite and non-negative, got {self.depth_noise_m * 1e3}")
        if not (0.0 <= self.clutter <= 1.0):
            raise InputError(f"--clutter must be a fraction between 0 and 1, got {self.clutter}")
        if not self.split or "/" in self.split:
            raise InputError(f"--split must be a folder name, got {self.split!r}")
