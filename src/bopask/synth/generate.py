"""`synth(cfg)`: write a BOP-format tree of procedural table-top scenes.

Layout written under `cfg.out` (BOP's, classic single-sensor):
  camera.json, test_targets_bop19.json, synth.json (the configuration, without `out`; marks the
      folder as a synth tree that a rerun may replace whole)
  models/obj_{id:06d}.ply (mm, binary, normals + colours), models_info.json, objects.json
  {split}/{scene_id:06d}/rgb/{im_id:06d}.png, depth/ (uint16 mm, depth_scale 1.0), mask/, mask_visib/
      ({im_id:06d}_{gt_idx:06d}.png, uint8 0/255), scene_camera.json (cam_K, depth_scale, cam_R_w2c,
      cam_t_w2c [mm]), scene_gt.json (cam_R_m2c, cam_t_m2c [mm], obj_id), scene_gt_info.json
World frame of cam_R_w2c / cam_t_w2c: z up, table top at z = 0, origin at the table's centre.
A fraction `clutter` of the scenes is packed tightly (`placement.place_cluttered`): scene s is cluttered
when floor((s + 1)·clutter) > floor(s·clutter), so that the default 0.5 clutters scenes 1, 3, 5, ... and
any two consecutive scenes include one cluttered; the other scenes are placed loosely (`place_objects`).
The same configuration writes byte-identical files: one generator per scene from (seed, scene_id).
"""

from __future__ import annotations

import json
import shutil
from collections import Counter
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from bopask import __version__
from bopask.errors import InputError
from bopask.geometry import make_T, transform_points
from bopask.io.images import write_png
from bopask.io.models import write_ply
from bopask.render import render_instance, render_scene
from bopask.synth.cameras import intrinsics, sample_camera
from bopask.synth.catalogue import CATALOGUE
from bopask.synth.config import SynthConfig
from bopask.synth.gt_info import gt_info_entry
from bopask.synth.meshes import SynthModel, make_model
from bopask.synth.models_info import models_info, objects_json
from bopask.synth.placement import TABLE_SIZE_M, choose_objects, place_cluttered, place_objects
from bopask.synth.shading import in_shadow, shade

LIGHT_ELEVATION_DEG = (45.0, 80.0)
TARGET_HEIGHT_M = 0.05  # cameras look at this height above the objects' centre on the table
TARGETS_MIN_VISIB = 0.1  # BOP's test targets: instances at least 10% visible


def _dump(path: Path, obj: Any) -> None:
    """JSON with fixed formatting (stable bytes)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj, indent=2) + "\n", encoding="utf-8")


def _Rt_mm(T: np.ndarray) -> tuple[list[float], list[float]]:
    """BOP's row-major rotation (9,) and translation (3,) [mm] of T (4, 4) [m], rounded as written."""
    return [round(float(x), 10) for x in T[:3, :3].ravel()], [round(float(x) * 1e3, 6) for x in T[:3, 3]]


def _T_from_Rt_mm(R: list[float], t_mm: list[float]) -> np.ndarray:
    return make_T(np.array(R).reshape(3, 3), np.array(t_mm) * 1e-3)


def _table_mesh() -> tuple[np.ndarray, np.ndarray]:
    """Vertices (8, 3) [m] and faces (12, 3) of the table slab, top face at world z = 0."""
    sx, sy, th = TABLE_SIZE_M
    box = trimesh.creation.box(extents=(sx, sy, th))
    return np.asarray(box.vertices) - [0.0, 0.0, th / 2], np.asarray(box.faces, np.int64)


def write_models(models_dir: Path, models: dict[int, SynthModel]) -> None:
    """All catalogue models as PLY [mm], models_info.json and objects.json."""
    for oid, m in models.items():
        write_ply(models_dir / f"obj_{oid:06d}.ply", m.vertices_mm, m.faces, m.normals, m.vertex_colors)
    _dump(models_dir / "models_info.json", models_info(models))
    _dump(models_dir / "objects.json", objects_json(models))


def _write_scene(cfg: SynthConfig, scene_id: int, models: dict[int, SynthModel]) -> list[dict]:
    """Render and write one scene; returns its test targets."""
    rng = np.random.default_rng([cfg.seed, scene_id])
    # Noise has its own stream, so that noisy and exact trees share every pose and image but depth.
    noise_rng = np.random.default_rng([cfg.seed, scene_id, 1])
    place = place_cluttered if cfg.is_cluttered(scene_id) else place_objects
    places = place(rng, models, choose_objects(rng, len(models), cfg.objects))
    center = np.mean([p.T_world_from_model[:3, 3] for p in places], axis=0) * [1, 1, 0] + [0, 0, TARGET_HEIGHT_M]
    el, az = np.deg2rad(rng.uniform(*LIGHT_ELEVATION_DEG)), rng.uniform(0, 2 * np.pi)
    light_world = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    table_v, table_f = _table_mesh()
    K = intrinsics(cfg.width, cfg.height)
    sdir = Path(cfg.out) / cfg.split / f"{scene_id:06d}"
    cams, gts, infos, targets = {}, {}, {}, []
    for im_id in range(cfg.frames):
        R_w2c, t_w2c = _Rt_mm(sample_camera(rng, center))
        T_cam_from_world = _T_from_Rt_mm(R_w2c, t_w2c)
        cams[str(im_id)] = {"cam_K": [float(x) for x in K.ravel()], "depth_scale": 1.0,
                            "cam_R_w2c": R_w2c, "cam_t_w2c": t_w2c}
        gts[str(im_id)], posed = [], []
        for p in places:
            R, t = _Rt_mm(T_cam_from_world @ p.T_world_from_model)
            gts[str(im_id)].append({"cam_R_m2c": R, "cam_t_m2c": t, "obj_id": p.obj_id})
            # Render the pose exactly as written, so that readers reproduce the masks.
            posed.append((transform_points(_T_from_Rt_mm(R, t), models[p.obj_id].vertices_m), models[p.obj_id].faces))
        sr = render_scene([*posed, (transform_points(T_cam_from_world, table_v), table_f)], K, cfg.width, cfg.height)
        depth_m = sr.depth_m.astype(np.float64)
        if cfg.depth_noise_m > 0:
            depth_m = np.where(depth_m > 0, depth_m + noise_rng.normal(0.0, cfg.depth_noise_m, depth_m.shape), 0.0)
        depth_mm = np.clip(np.rint(depth_m * 1e3), 0, 65535).astype(np.uint16)
        write_png(sdir / "depth" / f"{im_id:06d}.png", depth_mm)
        shadow = in_shadow(sr, K, posed, T_cam_from_world[:3, :3] @ light_world)
        rgb = shade(sr, [models[p.obj_id].face_colors for p in places], K, T_cam_from_world, light_world, shadow)
        write_png(sdir / "rgb" / f"{im_id:06d}.png", rgb)
        infos[str(im_id)] = []
        for k, (v_cam, faces) in enumerate(posed):
            full = render_instance(v_cam, faces, K, cfg.width, cfg.height)
            visib = sr.instance_id == k
            name = f"{im_id:06d}_{k:06d}.png"
            write_png(sdir / "mask" / name, np.where(full.depth_m > 0, 255, 0).astype(np.uint8))
            write_png(sdir / "mask_visib" / name, np.where(visib, 255, 0).astype(np.uint8))
            infos[str(im_id)].append(gt_info_entry(full, visib, depth_mm * 1e-3))
        counts = Counter(p.obj_id for p, e in zip(places, infos[str(im_id)], strict=True)
                         if e["visib_fract"] >= TARGETS_MIN_VISIB)
        targets += [{"im_id": im_id, "inst_count": n, "obj_id": o, "scene_id": scene_id}
                    for o, n in sorted(counts.items())]
    _dump(sdir / "scene_camera.json", cams)
    _dump(sdir / "scene_gt.json", gts)
    _dump(sdir / "scene_gt_info.json", infos)
    return targets


def synth(cfg: SynthConfig) -> Path:
    """Write the synthetic BOP tree of `cfg` and return its root (cfg.out)."""
    out = Path(cfg.out)
    if out.exists() and not out.is_dir():
        raise InputError("output exists and is not a folder", out)
    if out.is_dir() and any(out.iterdir()):
        # Replace an earlier synth tree whole (no stale scenes), but never someone else's folder.
        if not (out / "synth.json").is_file():
            raise InputError("output folder is not empty and holds no synth.json: choose another OUT", out)
        shutil.rmtree(out)
    _dump(out / "synth.json", {"tool": "bopask synth", "version": __version__,
                               "config": {k: v for k, v in asdict(cfg).items() if k != "out"}})
    models = {i + 1: make_model(i + 1, item) for i, item in enumerate(CATALOGUE)}
    write_models(out / "models", models)
    K = intrinsics(cfg.width, cfg.height)
    _dump(out / "camera.json", {"cx": K[0, 2], "cy": K[1, 2], "depth_scale": 1.0, "fx": K[0, 0], "fy": K[1, 1],
                                "height": cfg.height, "width": cfg.width})
    targets = []
    for scene_id in range(cfg.scenes):
        targets += _write_scene(cfg, scene_id, models)
    _dump(out / "test_targets_bop19.json", targets)
    return out
