"""The vectorised static-layout grouping against a copy of the per-pair loop it replaced: same layouts,
same matches, same registrations, on synthetic scenes (static, cluttered, moved, duplicated, shuffled,
symmetric models) and on the real LM-O sample."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from bopask.geometry import box_corners, invert_T, transform_points
from bopask.io.bop import BopDataset, Frame
from bopask.io.models import ModelInfo, ModelSet
from bopask.perception.masks import has_model
from bopask.world.layouts import LayoutConfig, _Group, _group_frames, _kabsch, _usable_frames


# --- Reference: the grouping as it was before vectorisation (verbatim), for comparison only. ---
def _ref_key_points(info: ModelInfo) -> tuple[np.ndarray, list[np.ndarray]]:
    if info.symmetries_continuous:
        s = info.symmetries_continuous[0]
        axis = np.asarray(s["axis"], float)
        c = np.asarray(s["offset_m"], float)
        r = 0.5 * float(np.max(info.bbox_size_m))
        return np.stack([c, c + r * axis, c - r * axis]), [np.eye(4)]
    return box_corners(info.bbox_min_m, info.bbox_size_m), [np.eye(4), *info.symmetries_discrete]


def _ref_deviation(T_a: np.ndarray, T_b: np.ndarray, info: ModelInfo) -> tuple[float, np.ndarray, np.ndarray]:
    pts, syms = _ref_key_points(info)
    pb = transform_points(T_b, pts)
    best = None
    for S in syms:
        pa = transform_points(T_a @ S, pts)
        dev = float(np.max(np.linalg.norm(pa - pb, axis=1)))
        if best is None or dev < best[0]:
            best = (dev, pa, pb)
    return best


def _ref_register(g: _Group, insts: list, models: ModelSet, cfg: LayoutConfig
                  ) -> tuple[np.ndarray, dict[int, int], float] | None:
    best = None
    for oid, _, T_ro in g.objects:
        for inst in insts:
            if inst.obj_id != oid:
                continue
            H = T_ro @ invert_T(inst.T_cam_from_model)
            match, used, src, dst, devs = {}, set(), [], [], []
            n_common = 0
            for inst2 in insts:
                cands = [j for j, o in enumerate(g.objects) if o[0] == inst2.obj_id and j not in used]
                if not cands:
                    continue
                n_common += 1
                scored = [(_ref_deviation(H @ inst2.T_cam_from_model, g.objects[j][2], models.info[inst2.obj_id]),
                           j) for j in cands]
                (dev, pa, pb), j = min(scored, key=lambda s: s[0][0])
                if dev <= cfg.tol_m:
                    match[j] = inst2.gt_idx
                    used.add(j)
                    src.append(transform_points(invert_T(H), pa))
                    dst.append(pb)
                    devs.append(dev)
            if len(match) < n_common or len(match) < min(cfg.min_common, len(g.objects), len(insts)):
                continue
            if best is None or len(match) > len(best[1]) or (len(match) == len(best[1]) and max(devs) < best[2]):
                best = (_kabsch(np.concatenate(src), np.concatenate(dst)), match, max(devs))
    return best


def _ref_group_frames(frames: list[Frame], models: ModelSet, cfg: LayoutConfig) -> list[_Group]:
    groups: list[_Group] = []
    for fr in frames:
        insts = [i for i in fr.instances if has_model(models, i.obj_id)]
        fits = [(g, r) for g in groups if (r := _ref_register(g, insts, models, cfg)) is not None]
        if fits:
            g, (T_rc, match, dev) = max(fits, key=lambda x: (len(x[1][1]), -x[1][2]))
            matched_gt = set(match.values())
            for inst in insts:
                if inst.gt_idx not in matched_gt:
                    match[len(g.objects)] = inst.gt_idx
                    g.objects.append((inst.obj_id, inst.gt_idx, T_rc @ inst.T_cam_from_model))
            g.members.append((fr, T_rc, match))
            g.max_dev_m = max(g.max_dev_m, dev)
        else:
            g = _Group([(i.obj_id, i.gt_idx, i.T_cam_from_model) for i in insts])
            g.members.append((fr, np.eye(4), {k: i.gt_idx for k, i in enumerate(insts)}))
            groups.append(g)
    return groups
# --- end of reference ---


def _assert_same_grouping(root: Path, split: str, cfg: LayoutConfig) -> list[int]:
    """Both groupings of every scene agree; returns the number of layouts per scene."""
    ds = BopDataset(root)
    counts = []
    for sid in ds.scene_ids(split):
        frames, _ = _usable_frames(ds, split, sid, None, None)
        new, ref = _group_frames(frames, ds.models, cfg), _ref_group_frames(frames, ds.models, cfg)
        assert [[fr.im_id for fr, _, _ in g.members] for g in new] == [[fr.im_id for fr, _, _ in g.members]
                                                                       for g in ref]
        for gn, gr in zip(new, ref, strict=True):
            assert [(o, gi) for o, gi, _ in gn.objects] == [(o, gi) for o, gi, _ in gr.objects]
            np.testing.assert_allclose([T for *_, T in gn.objects], [T for *_, T in gr.objects], rtol=0, atol=1e-9)
            for (_, T_n, m_n), (_, T_r, m_r) in zip(gn.members, gr.members, strict=True):
                assert list(m_n.items()) == list(m_r.items())  # same matches, same order
                np.testing.assert_allclose(T_n, T_r, rtol=0, atol=1e-9)
            assert gn.max_dev_m == pytest.approx(gr.max_dev_m, abs=1e-12)
        counts.append(len(new))
    return counts


@pytest.fixture(scope="module")
def synth8(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`bopask synth --scenes 8 --frames 12 --objects 5 --seed 11` (small images: the same poses, faster)."""
    from bopask.synth import SynthConfig, synth

    out = tmp_path_factory.mktemp("synth8") / "synth"
    synth(SynthConfig(out=out, scenes=8, frames=12, objects=5, seed=11, width=64, height=48))
    return out


def _edited_copy(src: Path, dst: Path, edit) -> Path:
    """A copy of a synthetic tree whose scene_gt entries are rewritten by edit(scene_id, im_id, gts)."""
    shutil.copytree(src, dst)
    for scene in sorted((dst / "test").iterdir()):
        path = scene / "scene_gt.json"
        gts = json.loads(path.read_text())
        path.write_text(json.dumps({k: edit(int(scene.name), int(k), v) for k, v in gts.items()}))
        (scene / "scene_gt_info.json").unlink()  # its per-instance lists no longer line up
    return dst


def _moved(gt: dict, dx_mm: float) -> dict:
    """The instance moved by dx_mm along its model's x axis (one world displacement in every frame)."""
    R = np.reshape(gt["cam_R_m2c"], (3, 3))
    return gt | {"cam_t_m2c": (np.asarray(gt["cam_t_m2c"], float) + R[:, 0] * dx_mm).tolist()}


def test_symmetric_models_are_present(synth8):
    info = json.loads((synth8 / "models" / "models_info.json").read_text())
    assert any(v.get("symmetries_discrete") for v in info.values())
    assert any(v.get("symmetries_continuous") for v in info.values())


@pytest.mark.parametrize("cfg", [LayoutConfig(), LayoutConfig(tol_m=0.003, min_common=3)])
def test_static_and_cluttered_scenes(synth8, cfg):
    assert _assert_same_grouping(synth8, "test", cfg) == [1] * 8


def test_an_object_moved_2cm_in_half_the_frames(synth8, tmp_path):
    root = _edited_copy(synth8, tmp_path / "moved",
                        lambda s, im, gts: [_moved(g, 20.0) if k == s % len(gts) and im % 2 else g
                                            for k, g in enumerate(gts)])
    assert _assert_same_grouping(root, "test", LayoutConfig()) == [2] * 8


def _symmetry_mm(entry: dict) -> np.ndarray | None:
    """A model's first symmetry (4, 4) [mm]: its discrete one, or a 1 rad turn about its continuous axis."""
    if entry.get("symmetries_discrete"):
        return np.reshape(entry["symmetries_discrete"][0], (4, 4))
    if entry.get("symmetries_continuous"):
        s = entry["symmetries_continuous"][0]
        axis, o = np.asarray(s["axis"], float), np.asarray(s["offset"], float)
        K = np.cross(np.eye(3), axis / np.linalg.norm(axis))  # cross-product matrix of the unit axis
        R = np.eye(3) + np.sin(1.0) * K + (1 - np.cos(1.0)) * K @ K
        return np.block([[R, (o - R @ o)[:, None]], [np.zeros((1, 3)), np.ones((1, 1))]])
    return None


def test_poses_given_modulo_the_symmetries(synth8, tmp_path):
    info = json.loads((synth8 / "models" / "models_info.json").read_text())

    def edit(s: int, im: int, gts: list[dict]) -> list[dict]:
        out = [gts[0]]  # left as is: registrations anchor on an instance's pose as annotated
        for g in gts[1:]:
            S = _symmetry_mm(info[str(g["obj_id"])])
            if S is not None and im % 2:  # the same physical pose, annotated through the symmetry
                R = np.reshape(g["cam_R_m2c"], (3, 3))
                g = g | {"cam_R_m2c": (R @ S[:3, :3]).ravel().tolist(),
                         "cam_t_m2c": (R @ S[:3, 3] + np.asarray(g["cam_t_m2c"], float)).tolist()}
            out.append(g)
        return out

    root = _edited_copy(synth8, tmp_path / "sym", edit)
    assert _assert_same_grouping(root, "test", LayoutConfig()) == [1] * 8


def test_duplicates_shuffled_and_missing_instances_and_near_tolerance_moves(synth8, tmp_path):
    def edit(s: int, im: int, gts: list[dict]) -> list[dict]:
        rng = np.random.default_rng(1000 * s + im)
        out = [*gts, _moved(gts[0], 150.0), _moved(gts[1], -120.0)]  # a second instance of two models
        out[2] = _moved(out[2], [0.0, 9.0, 11.0, 25.0][im % 4])  # within, just past, well past tol_m
        if im % 3 == 2:
            out.pop(int(rng.integers(len(out))))  # an instance not annotated in this frame
        return [out[k] for k in rng.permutation(len(out))]

    root = _edited_copy(synth8, tmp_path / "hard", edit)
    counts = _assert_same_grouping(root, "test", LayoutConfig())
    assert max(counts) > 1


@pytest.mark.parametrize("cfg", [LayoutConfig(), LayoutConfig(tol_m=0.003), LayoutConfig(tol_m=0.03, min_common=3)])
def test_lmo_sample(lmo_root, cfg):
    counts = _assert_same_grouping(lmo_root, "test", cfg)
    assert counts[0] > 1  # LM-O's objects move between frames
