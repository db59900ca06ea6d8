"""`generate` throughput on a synthetic dataset: frames/s and records/s, beside the time only to read
and decode the same images (the floor any generator pays)."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path


def main() -> None:
    from bopask.io.bop import BopDataset
    from bopask.qa.config import GenerateConfig
    from bopask.qa.generate import generate
    from bopask.synth import SynthConfig, synth

    with tempfile.TemporaryDirectory() as tmp:
        root = synth(SynthConfig(out=Path(tmp) / "synth", scenes=2, frames=3, objects=6, seed=1))
        ds = BopDataset(root)
        t = time.perf_counter()
        n_frames = 0
        for sid in ds.scene_ids("test"):
            for fr in ds.scene("test", sid).frames():
                fr.rgb()
                fr.depth_m()
                n_frames += 1
        t_read = time.perf_counter() - t
        print(f"read+decode rgb+depth: {n_frames} frames in {t_read:.3f} s ({n_frames / t_read:.1f} frames/s)")
        for label, types in (("pose+spatial+depth", ("pose", "spatial", "depth")), ("all six types", None)):
            cfg = GenerateConfig(root=root, out=Path(tmp) / label.replace("+", "_").replace(" ", "_"), progress=False,
                                 **({"types": types} if types else {}))
            t = time.perf_counter()
            m = generate(cfg)
            dt = time.perf_counter() - t
            print(f"generate {label}: {n_frames} frames, {m['records']} records in {dt:.2f} s = "
                  f"{n_frames / dt:.2f} frames/s, {m['records'] / dt:.1f} records/s; "
                  f"{dt / t_read:.0f}x the read+decode time")


if __name__ == "__main__":
    main()
