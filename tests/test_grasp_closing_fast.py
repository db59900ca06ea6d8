"""`closing.close_fingers` (sparse contact patches) against the dense implementation it replaced, kept here
as the reference: on the inputs `warm_model_grasps` feeds it for the synthetic and LM-O models, and on
random grasp frames (many touch nothing). Masks, widths and frames must be identical; contacts, normals and
cone cosines may differ only by float64 summation order (the reference's normal sums are BLAS products
whose rounding depends on how many grasps share its chunk)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import bopask.grasp.closing as closing
import bopask.grasp.sampler as sampler
from bopask.grasp.api import GraspConfig, _surface, warm_model_grasps
from bopask.grasp.cache import GraspCache
from bopask.grasp.closing import Closure, close_fingers
from bopask.grasp.gripper import FRANKA_HAND
from bopask.io.bop import BopDataset
from bopask.scene import SceneObject
from helpers_closing import close_fingers_reference

FIELDS = ("T_frame_from_grasp", "width_m", "contacts", "normals", "cone_cos", "ok")
EXACT = ("T_frame_from_grasp", "width_m", "ok")
SUM_ORDER_TOL = 1e-12  # float64 sums of ≤ a few hundred unit normals in another order


# --- inputs ---

def sampler_inputs(root: Path, monkeypatch: pytest.MonkeyPatch) -> list[tuple[tuple, dict]]:
    """The arguments of every `close_fingers` call `warm_model_grasps` makes for each of root's models."""
    calls: list[tuple[tuple, dict]] = []

    def recording(*args, **kwargs) -> Closure:
        calls.append((args, kwargs))
        return close_fingers(*args, **kwargs)

    ds = BopDataset(root)
    with monkeypatch.context() as m:
        m.setattr(sampler, "close_fingers", recording)
        for oid in ds.models.obj_ids:
            warm_model_grasps(ds.models.get(oid), GraspCache())
    return calls


def random_inputs(root: Path, n: int, seed: int) -> list[tuple[tuple, dict]]:
    """n random grasp frames per model of root, centred within 3 cm of a surface sample, random openings."""
    ds, cfg, rng = BopDataset(root), GraspConfig(), np.random.default_rng(seed)
    out = []
    for oid in ds.models.obj_ids:
        p, nrm, n_check, edge = _surface(SceneObject(oid, 0, np.eye(4), ds.models.get(oid)), cfg.n_points, cfg.seed,
                                         GraspCache())
        q, r = np.linalg.qr(rng.standard_normal((n, 3, 3)))
        R = q * np.sign(np.diagonal(r, axis1=1, axis2=2))[:, None, :]
        R[:, :, 2] *= np.sign(np.linalg.det(R))[:, None]  # proper rotations
        T = np.tile(np.eye(4), (n, 1, 1))
        T[:, :3, :3] = R
        T[:, :3, 3] = p[rng.integers(0, len(p), n)] + rng.uniform(-0.03, 0.03, (n, 3))
        args = (T, rng.uniform(0.01, 0.08, n), p, nrm, FRANKA_HAND, 0.004, 0.02, n_check, edge)
        out.append((args, {}))
    return out


def compare(calls: list[tuple[tuple, dict]]) -> dict[str, int]:
    """Asserts the fast and the reference closure agree on every call; counts (grasps, touching grasps,
    and per field the grasps whose values are not bit-identical)."""
    counts = {"grasps": 0, "ok": 0} | {f"differ_{f}": 0 for f in FIELDS}
    for args, kwargs in calls:
        new, ref = close_fingers(*args, **kwargs), close_fingers_reference(*args, **kwargs)
        counts["grasps"] += len(ref.ok)
        counts["ok"] += int(ref.ok.sum())
        for f in FIELDS:
            a, b = getattr(new, f), getattr(ref, f)
            assert a.shape == b.shape and a.dtype == b.dtype, f
            if f in EXACT:
                np.testing.assert_array_equal(a, b, err_msg=f)
            else:
                np.testing.assert_allclose(a, b, rtol=0, atol=SUM_ORDER_TOL, err_msg=f)
            counts[f"differ_{f}"] += int((a != b).reshape(len(a), -1).any(1).sum()) if len(a) else 0
    return counts


@pytest.mark.slow
def test_closing_matches_reference_synth(synth_root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    counts = compare(sampler_inputs(synth_root, monkeypatch) + random_inputs(synth_root, 256, 0))
    print("synth:", counts)
    assert counts["ok"] > 1000  # the comparison covers many real grasps


@pytest.mark.slow
def test_closing_matches_reference_lmo(lmo_root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    calls = [((args[0][::4], args[1][::4], *args[2:]), kw) for args, kw in sampler_inputs(lmo_root, monkeypatch)]
    counts = compare(calls + random_inputs(lmo_root, 256, 1))
    print("LM-O:", counts)
    assert counts["ok"] > 500


def test_closing_independent_of_chunk(synth_root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Grasps come out bit-identical whichever chunk they are processed in."""
    calls = random_inputs(synth_root, 200, 2)
    base = [close_fingers(*a, **k) for a, k in calls]
    monkeypatch.setattr(closing, "CHUNK", 17)
    for (a, k), b in zip(calls, base, strict=True):
        r = close_fingers(*a, **k)
        for f in FIELDS:
            np.testing.assert_array_equal(getattr(r, f), getattr(b, f), err_msg=f)
