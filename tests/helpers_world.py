"""Realistic table-top captures for the world-frame tests: rooms with floors, walls and other furniture,
small / cluttered / wall-side tables, counters and shelves, trays, seen through sensor models; each
rendered from a known camera pose (`render_capture`) and scored against it (`evaluate`).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from bopask.geometry import invert_T, make_T, transform_points
from bopask.io.images import write_png
from bopask.render import render_scene
from helpers_sensors import DepthSensor, simulate_depth

MAX_UP_DEG = 1.0
MAX_HEIGHT_M = 0.015
FLOOR_Z = -0.74


def box(lo, hi) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return trimesh.creation.box(extents=hi - lo, transform=make_T(np.eye(3), (lo + hi) / 2))


def cylinder(xy, r, h, z0=0.0) -> trimesh.Trimesh:
    return trimesh.creation.cylinder(radius=r, height=h, sections=24,
                                     transform=make_T(np.eye(3), [xy[0], xy[1], z0 + h / 2]))


@dataclass
class World:
    """Meshes in the world frame (z up, the support at z = 0): static ones, then the objects (mask ids 1..)."""

    static: list = field(default_factory=list)
    objects: list = field(default_factory=list)
    dark: list = field(default_factory=list)  # object indices (0-based) that return little depth
    unmasked_objects: int = 0  # the last objects are left out of mask.png (a tray nobody segmented)
    support: int = -1  # index in static of the support surface's mesh


def table(w: World, sx: float, sy: float, cx=0.0, cy=0.0, top_z=0.0, legs=True) -> None:
    if top_z == 0.0:
        w.support = len(w.static)
    w.static.append(box([cx - sx / 2, cy - sy / 2, top_z - 0.025], [cx + sx / 2, cy + sy / 2, top_z]))
    if legs:
        for ex in (-1, 1):
            for ey in (-1, 1):
                x, y = cx + ex * (sx / 2 - 0.04), cy + ey * (sy / 2 - 0.04)
                w.static.append(box([x - 0.02, y - 0.02, FLOOR_Z], [x + 0.02, y + 0.02, top_z - 0.025]))


def room(w: World, back_y: float | None = 1.6, side_x: float | None = None) -> None:
    w.static.append(box([-5, -5, FLOOR_Z - 0.02], [5, 5, FLOOR_Z]))
    if back_y is not None:
        w.static.append(box([-5, back_y, FLOOR_Z], [5, back_y + 0.05, 1.8]))
    if side_x is not None:
        w.static.append(box([side_x, -5, FLOOR_Z], [side_x + 0.05, 5, 1.8]))


def scatter(w: World, rng: np.random.Generator, lo, hi, n: int, cover: float | None = None, z0=0.0) -> None:
    """Boxes and cylinders standing on z = z0 inside the xy rectangle lo..hi, not overlapping; n of them,
    or (cover) until they cover that fraction of the rectangle."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    area = np.prod(hi - lo)
    placed: list[tuple[np.ndarray, float]] = []
    covered = 0.0
    for _ in range(4000):
        if (cover is None and len(placed) >= n) or (cover is not None and covered >= cover * area):
            break
        r = min(rng.uniform(0.025, 0.07), 0.5 * float(np.min(hi - lo)))
        c = rng.uniform(lo + r, hi - r)
        if any(np.linalg.norm(c - p) < r + q + 0.005 for p, q in placed):
            continue
        h = rng.uniform(0.04, 0.25)
        if rng.random() < 0.5:
            w.objects.append(cylinder(c, r, h, z0))
            covered += np.pi * r * r
        else:
            s = r * np.sqrt(2) * 0.98
            w.objects.append(box([c[0] - s / 2, c[1] - s / 2, z0], [c[0] + s / 2, c[1] + s / 2, z0 + h]))
            covered += s * s
        placed.append((c, r))


def build_world(kind: str, rng: np.random.Generator) -> World:
    w = World()
    if kind == "small_table":  # 0.6 x 0.4 m in a room: the floor around it is the largest plane
        room(w, back_y=2.2, side_x=-2.0)
        table(w, 0.6, 0.4)
        scatter(w, rng, [-0.27, -0.17], [0.27, 0.17], 3)
    elif kind == "small_table_bare":
        room(w, back_y=2.0)
        table(w, 0.6, 0.4)
        scatter(w, rng, [-0.27, -0.17], [0.27, 0.17], 1)
    elif kind == "wall_table":  # pushed against a wall rising from its back edge
        room(w, back_y=0.35)
        table(w, 1.2, 0.7)
        scatter(w, rng, [-0.55, -0.3], [0.55, 0.3], 5)
    elif kind == "cluttered":  # objects cover half of the top
        room(w)
        table(w, 0.9, 0.6)
        scatter(w, rng, [-0.44, -0.29], [0.44, 0.29], 0, cover=0.5)
    elif kind == "counter":  # kitchen counter: cabinet front down to the floor, backsplash, wall cupboard
        room(w, back_y=0.3)
        w.support = len(w.static)
        w.static.append(box([-1.5, -0.3, FLOOR_Z], [1.5, 0.3, 0.0]))
        w.static.append(box([-1.5, -0.02, 0.45], [1.5, 0.3, 1.1]))  # cupboard, its underside faces down
        scatter(w, rng, [-0.6, -0.25], [0.6, 0.2], 5)
    elif kind == "shelf":  # shelf boards 0.35 m apart: the objects are on the middle one
        room(w, back_y=0.2)
        w.support = len(w.static) + 1
        for z in (-0.35, 0.0, 0.35):
            w.static.append(box([-0.6, -0.2, z - 0.02], [0.6, 0.2, z]))
        for x in (-0.6, 0.6):
            w.static.append(box([x - 0.02, -0.2, FLOOR_Z], [x + 0.02, 0.2, 0.8]))
        scatter(w, rng, [-0.55, -0.18], [0.55, 0.18], 5)
    elif kind in ("tray", "tray_unmasked"):  # a tray (1.5 cm) with two objects; four more on the table
        room(w)
        table(w, 1.0, 0.6)
        scatter(w, rng, [-0.48, -0.28], [-0.05, 0.28], 4)
        scatter(w, rng, [0.1, -0.1], [0.38, 0.1], 2, z0=0.015)
        w.objects.append(box([0.08, -0.12, 0.0], [0.40, 0.12, 0.015]))
        w.unmasked_objects = 1 if kind == "tray_unmasked" else 0
    elif kind == "box_lid":  # a box (lid 8 cm up, 0.3 x 0.2 m) with one object on it, three beside it
        room(w)
        table(w, 1.0, 0.6)
        scatter(w, rng, [-0.48, -0.28], [0.0, 0.28], 3)
        scatter(w, rng, [0.12, -0.06], [0.36, 0.06], 1, z0=0.08)
        w.objects.append(box([0.09, -0.1, 0.0], [0.39, 0.1, 0.08]))
    elif kind == "floor_clutter":  # a bare-ish desk; boxes, a bin and a bag on the floor around it
        room(w, back_y=1.5)
        table(w, 0.8, 0.5)
        scatter(w, rng, [-0.37, -0.22], [0.37, 0.22], 2)
        w.static += [box([0.55, -0.4, FLOOR_Z], [0.85, -0.1, FLOOR_Z + 0.3]),
                     cylinder([-0.7, -0.2], 0.15, 0.35, FLOOR_Z), box([-0.3, -0.75, FLOOR_Z], [0.1, -0.5, FLOOR_Z + 0.2])]
    elif kind == "coffee_table":  # a low table next to the desk, also bare and horizontal
        room(w, back_y=1.8)
        table(w, 0.8, 0.5)
        table(w, 0.6, 0.6, cx=0.9, cy=0.1, top_z=-0.3)
        scatter(w, rng, [-0.37, -0.22], [0.37, 0.22], 4)
    else:
        raise ValueError(kind)
    w.dark = [i for i in range(len(w.objects) - w.unmasked_objects) if rng.random() < 0.3]
    return w


def camera_pose(target: np.ndarray, pitch_deg: float, height_m: float, azimuth_deg: float,
                roll_deg: float) -> np.ndarray:
    """T_world_from_cam of a camera height_m above the table plane (z = 0), its optical axis pitched down by
    pitch_deg towards target (3,), coming from azimuth_deg, rolled by roll_deg about the optical axis."""
    p, a = np.radians(pitch_deg), np.radians(azimuth_deg)
    f = np.array([np.cos(p) * np.sin(a), np.cos(p) * np.cos(a), -np.sin(p)])
    eye = target - f * (height_m - target[2]) / np.sin(p)
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    c, s = np.cos(np.radians(roll_deg)), np.sin(np.radians(roll_deg))
    roll = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return make_T(np.stack([r, np.cross(f, r), f], 1) @ roll, eye)


@dataclass(frozen=True)
class Case:
    name: str
    kind: str
    sensor: DepthSensor
    pitch_deg: float
    height_m: float
    roll_deg: float = 0.0
    azimuth_deg: float = 0.0
    target: tuple = (0.0, 0.0, 0.0)
    depth_file: str = "png1"  # png1 (depth_scale 1.0), png01 (0.1), npy
    seed: int = 0


def render_capture(case: Case, out: Path, with_mask: bool) -> tuple[np.ndarray, dict]:
    """Write the capture folder of a case; return its true T_world_from_cam and facts about the image."""
    rng = np.random.default_rng(case.seed)
    w = build_world(case.kind, rng)
    T_wc = camera_pose(np.asarray(case.target, float), case.pitch_deg, case.height_m, case.azimuth_deg,
                       case.roll_deg)
    T_cw = invert_T(T_wc)
    meshes = w.static + w.objects
    K = case.sensor.K()
    r = render_scene([(transform_points(T_cw, np.asarray(m.vertices)), np.asarray(m.faces)) for m in meshes],
                     K, case.sensor.width, case.sensor.height)
    n_static = len(w.static)
    depth = simulate_depth(r.depth_m, r.instance_id, case.sensor, rng, tuple(n_static + i for i in w.dark))
    out.mkdir(parents=True, exist_ok=True)
    shade = (60 + 180 * np.abs(r.normals_cam[..., 2])).astype(np.uint8)
    write_png(out / "rgb.png", np.repeat(shade[..., None], 3, axis=2))
    scale = {"png1": 1.0, "png01": 0.1, "npy": 1.0}[case.depth_file]
    if case.depth_file == "npy":
        np.save(out / "depth.npy", np.where(depth > 0, depth, np.nan).astype(np.float32))
    else:
        write_png(out / "depth.png", np.clip(np.round(depth * 1e3 / scale), 0, 65535).astype(np.uint16))
    (out / "camera.json").write_text(json.dumps({"cam_K": K.ravel().tolist(), "depth_scale": scale}))
    obj = r.instance_id - n_static + 1
    n_masked = len(w.objects) - w.unmasked_objects
    ids = np.where((obj >= 1) & (obj <= n_masked), obj, 0).astype(np.uint8)
    if with_mask:
        write_png(out / "mask.png", ids)
    top = (r.instance_id == w.support) & (r.normals_cam @ T_cw[:3, 2] > 0.9)  # its upward face
    facts = {"valid": float((depth > 0).mean()), "objects": float((ids > 0).mean()), "top": float(top.mean())}
    return T_wc, facts


def evaluate(case: Case, folder: Path, with_mask: bool) -> dict:
    """Run `world` on the case's capture folder: errors against the truth and the runtime."""
    from bopask.world.run import WorldConfig, world

    T_wc, facts = render_capture(case, folder, with_mask)
    t0, c0 = time.perf_counter(), time.process_time()
    js = world(WorldConfig(folder))
    dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    n = np.asarray(js["table_normal_cam"])
    up = np.degrees(np.arccos(np.clip(n @ T_wc[2, :3], -1, 1)))
    dh = js["camera_height_m"] - T_wc[2, 3]
    T = np.asarray(js["T_world_from_cam"])
    assert np.allclose(T[2, :3], n, atol=1e-9) and abs(T[2, 3] - js["camera_height_m"]) < 1e-9
    return {"case": case.name, "mask": with_mask, "sensor": case.sensor.name, "up_deg": float(up),
            "dh_m": float(dh), "s": dt, "cpu_s": cpu, "inliers": js["inliers"]} | facts


def format_table(rows: list[dict]) -> str:
    head = f"{'case':<26}{'mask':>5}  {'sensor':<18}{'top%':>5}{'obj%':>5}{'valid%':>7}{'up°':>7}{'dh mm':>8}{'s':>6}{'cpu s':>6}"
    lines = [head]
    for r in rows:
        ok = r["up_deg"] <= MAX_UP_DEG and abs(r["dh_m"]) <= MAX_HEIGHT_M
        lines.append(f"{r['case']:<26}{'yes' if r['mask'] else 'no':>5}  {r['sensor']:<18}{100 * r['top']:>5.0f}"
                     f"{100 * r['objects']:>5.0f}{100 * r['valid']:>7.0f}{r['up_deg']:>7.2f}"
                     f"{1e3 * r['dh_m']:>8.1f}{r['s']:>6.2f}{r['cpu_s']:>6.2f}{'' if ok else '  FAIL'}")
    return "\n".join(lines)
