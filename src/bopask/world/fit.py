"""Plane fitting: weighted least squares and a vectorised, seeded sequential RANSAC.

A plane is (n (3,) unit, d) with n·p + d = 0 for points p [m] on it; signed distance is n·p + d.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Plane:
    """A plane n·p + d = 0 and the indices of the points it was found on."""

    normal: np.ndarray  # (3,) unit
    d: float  # [m]
    inliers: np.ndarray  # (M,) int indices into the cloud it was fitted to

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distances (N,) [m] of points (N, 3) [m]."""
        return points @ self.normal + self.d


def plane_basis(n: np.ndarray) -> np.ndarray:
    """Two orthonormal in-plane axes (2, 3) of the plane with unit normal n (3,); (u, v, n) is right-handed."""
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(n, a)
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(n, u)])


def fit_plane_lsq(points: np.ndarray, weights: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """Weighted total-least-squares plane (n (3,), d) of points (N, 3), N ≥ 3: the normal is the
    smallest principal axis of the weighted covariance.
    """
    w = np.ones(len(points)) if weights is None else np.asarray(weights, float)
    c = (points * w[:, None]).sum(0) / w.sum()
    q = points - c
    cov = (q * w[:, None]).T @ q
    _, vecs = np.linalg.eigh(cov)
    n = vecs[:, 0]
    return n, float(-n @ c)


def refine_plane(points: np.ndarray, n: np.ndarray, d: float, threshold_m: np.ndarray | float,
                 weights: np.ndarray | None = None, iters: int = 3) -> tuple[np.ndarray, float, np.ndarray]:
    """Alternate inlier selection (|distance| < threshold, (N,) or scalar [m]) and least squares.

    Returns the refined (n, d) and the inlier mask (N,) bool of the last selection.
    """
    inl = np.abs(points @ n + d) < threshold_m
    for _ in range(iters):
        if inl.sum() < 3:
            break
        n2, d2 = fit_plane_lsq(points[inl], None if weights is None else weights[inl])
        if n2 @ n < 0:
            n2, d2 = -n2, -d2
        n, d = n2, d2
        inl = np.abs(points @ n + d) < threshold_m
    return n, d, inl


def _local_triplets(uv_px: np.ndarray, block_px: int, count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, 3) point indices, each triplet drawn inside one image block of block_px pixels, so that
    its three points likely lie on one surface even when that surface covers a small part of the image.
    """
    bu = uv_px[:, 0] // block_px
    bv = uv_px[:, 1] // block_px
    block = bv * (int(bu.max()) + 1) + bu
    order = np.argsort(block, kind="stable")
    sb = block[order]
    starts = np.searchsorted(sb, sb, side="left")
    ends = np.searchsorted(sb, sb, side="right")
    seed_pos = rng.integers(0, len(order), count)
    lo, hi = starts[seed_pos], ends[seed_pos]
    others = lo[:, None] + (rng.random((count, 2)) * (hi - lo)[:, None]).astype(np.int64)
    return order[np.concatenate([seed_pos[:, None], others], 1)]


def ransac_plane(points: np.ndarray, uv_px: np.ndarray, threshold_m: np.ndarray, rng: np.random.Generator,
                 hypotheses: int = 256, eval_points: int = 4000, block_px: int = 48, top: int = 6
                 ) -> tuple[np.ndarray, float, np.ndarray] | None:
    """The plane (n, d, inlier mask (N,)) with the most points within threshold_m (N,) [m].

    Hypotheses from image-local triplets are scored on a random subset, the best `top` are counted on all
    points and refined by least squares; the one with most inliers wins. None if no triplet is valid.
    """
    if len(points) < 3:
        return None
    tri = _local_triplets(uv_px, block_px, hypotheses, rng)
    a, b, c = points[tri[:, 0]], points[tri[:, 1]], points[tri[:, 2]]
    nrm = np.cross(b - a, c - a)
    ln = np.linalg.norm(nrm, axis=1)
    ok = ln > 1e-9
    if not np.any(ok):
        return None
    nrm = nrm[ok] / ln[ok, None]
    dd = -np.einsum("ij,ij->i", nrm, a[ok])
    sub = rng.choice(len(points), min(eval_points, len(points)), replace=False)
    score = (np.abs(points[sub] @ nrm.T + dd) < threshold_m[sub, None]).sum(0)
    best = None
    for h in np.argsort(-score, kind="stable")[:top]:
        n, d, inl = refine_plane(points, nrm[h], float(dd[h]), threshold_m, iters=2)
        if best is None or inl.sum() > best[2].sum():
            best = (n, d, inl)
    return best


def sequential_planes(points: np.ndarray, uv_px: np.ndarray, threshold_m: np.ndarray, rng: np.random.Generator,
                      max_planes: int = 6, min_points: int = 200, block_px: int = 48,
                      hypotheses: int = 256) -> list[Plane]:
    """Up to max_planes planes, each the RANSAC winner on the points the previous ones left over."""
    left = np.arange(len(points))
    out: list[Plane] = []
    while len(out) < max_planes and len(left) >= min_points:
        r = ransac_plane(points[left], uv_px[left], threshold_m[left], rng, hypotheses=hypotheses,
                         block_px=block_px)
        if r is None or r[2].sum() < min_points:
            break
        n, d, inl = r
        out.append(Plane(n, d, left[inl]))
        left = left[~inl]
    return out
