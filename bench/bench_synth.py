"""Speed of `bopask synth`: frames per second of the 2x3x6 tree, and `render_instance` (Open3D ray casting
over the projected box) per instance against a per-triangle PIL polygon rasteriser (the independent
checker's method) on the same posed meshes, as a ratio."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from bopask.geometry import project, transform_points
from bopask.io.bop import BopDataset
from bopask.render import render_instance
from bopask.synth import SynthConfig, synth

LMO = Path(__file__).resolve().parents[2] / "shared" / "data" / "lmo"


def pil_silhouette(vertices_cam: np.ndarray, faces: np.ndarray, K: np.ndarray, width: int, height: int) -> np.ndarray:
    """Baseline: fill every projected triangle with PIL (no z-test, no out-of-image extent)."""
    img = Image.new("L", (width, height), 0)
    draw = ImageDraw.Draw(img)
    uv = project(vertices_cam, K)
    for a, b, c in faces:
        draw.polygon([tuple(uv[a]), tuple(uv[b]), tuple(uv[c])], fill=1)
    return np.asarray(img, bool)


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        cfg = SynthConfig(out=Path(tmp) / "s", scenes=2, frames=3, objects=6, seed=1)
        t0, c0 = time.perf_counter(), time.process_time()
        root = synth(cfg)
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
        n_frames = cfg.scenes * cfg.frames
        # CPU time beside wall time: the machine is shared, and wall time is what others leave us.
        print(f"synth 2x3x6 at 640x480: {dt:.2f} s wall, {dc:.2f} s CPU, {n_frames / dt:.2f} frames/s")
        ds = BopDataset(root)
        posed = [(transform_points(i.T_cam_from_model, ds.models.get(i.obj_id).vertices_m),
                  ds.models.get(i.obj_id).faces, fr.camera.K) for sid in ds.scene_ids("test")
                 for fr in ds.scene("test", sid).frames() for i in fr.instances]
    compare("synth meshes (12-960 faces)", posed)
    if LMO.is_dir():
        ds = BopDataset(LMO)
        fr = ds.scene("test", 2).frame(3)
        compare("LM-O meshes (full models)", [(transform_points(i.T_cam_from_model, ds.models.get(i.obj_id).vertices_m),
                                               ds.models.get(i.obj_id).faces, fr.camera.K) for i in fr.instances])


def compare(what: str, posed: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> None:
    """Time render_instance and the PIL baseline side by side on the same posed meshes at 640x480."""
    t_rc, t_pil, ious = 0.0, 0.0, []
    for v, f, K in posed:
        t0 = time.perf_counter()
        mask = render_instance(v, f, K, 640, 480).depth_m > 0
        t1 = time.perf_counter()
        base = pil_silhouette(v, f, K, 640, 480)
        t2 = time.perf_counter()
        t_rc += t1 - t0
        t_pil += t2 - t1
        ious.append((mask & base).sum() / max(1, (mask | base).sum()))
    n = len(posed)
    print(f"{what}: render_instance {1e3 * t_rc / n:.2f} ms/instance, PIL per-triangle fill {1e3 * t_pil / n:.2f} "
          f"ms/instance: speed-up x{t_pil / t_rc:.2f} over {n} instances (mask IoU median {np.median(ious):.3f})")


if __name__ == "__main__":
    main()
