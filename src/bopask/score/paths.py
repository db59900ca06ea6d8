"""Batched path measures for trajectory scoring: arc-length resampling and discrete Fréchet distance."""

from __future__ import annotations

import numpy as np

_CHUNK = 4096  # records per block


def resample_paths(paths: list[np.ndarray], samples: int = 50) -> np.ndarray:
    """Each polyline (k_i, 2) [px], k_i ≥ 1, resampled to `samples` points evenly spaced along its length.

    → (n, samples, 2). A path of zero length gives `samples` copies of its point.
    """
    if not paths:
        return np.zeros((0, samples, 2))
    lens = np.fromiter((len(p) for p in paths), dtype=np.int64, count=len(paths))
    return resample_flat(np.concatenate([np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in paths]), lens,
                         samples)


def resample_flat(flat: np.ndarray, lens: np.ndarray, samples: int = 50) -> np.ndarray:
    """`resample_paths` of polylines laid end to end: flat (sum(lens), 2) [px], lens (n,) ≥ 1 each."""
    n = len(lens)
    if n == 0:
        return np.zeros((0, samples, 2))
    starts = np.concatenate([[0], np.cumsum(lens)[:-1]])
    L = int(lens.max())
    gather = starts[:, None] + np.minimum(np.arange(L)[None, :], lens[:, None] - 1)
    pad = flat[gather]  # (n, L, 2), tails repeat the last point (zero-length segments)
    if L == 1:
        return np.repeat(pad, samples, axis=1)
    seg = np.sqrt((np.diff(pad, axis=1) ** 2).sum(axis=2))  # (n, L-1)
    cum = np.concatenate([np.zeros((n, 1)), np.cumsum(seg, axis=1)], axis=1)  # (n, L)
    total = cum[:, -1:]
    s = np.linspace(0.0, 1.0, samples)[None, :] * total  # (n, samples)
    # segment of each sample by one global search: row r's knots, scaled to [0, 1], shifted by 2r
    safe = np.where(total > 0, total, 1.0)
    shift = 2.0 * np.arange(n)[:, None]
    knots = (cum / safe + shift).ravel()
    where = np.searchsorted(knots, (s / safe + shift).ravel(), side="right").reshape(n, samples) - 1
    base = (np.arange(n) * L)[:, None]
    idx = np.clip(where - base, 0, L - 2)
    flat_i = (base + idx).ravel()
    a = pad.reshape(-1, 2)[flat_i].reshape(n, samples, 2)
    b = pad.reshape(-1, 2)[flat_i + 1].reshape(n, samples, 2)
    sl = seg.ravel()[(np.arange(n) * (L - 1))[:, None] + idx]
    t = np.where(sl > 0, (s - cum.ravel()[flat_i].reshape(n, samples)) / np.where(sl > 0, sl, 1.0), 0.0)
    return a + np.clip(t, 0.0, 1.0)[..., None] * (b - a)


def discrete_frechet(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Discrete Fréchet distances (n,) between point sequences p (n, S, 2) and q (n, T, 2), same units.

    The coupling DP ca[i, j] = max(d[i, j], min(ca[i-1, j], ca[i-1, j-1], ca[i, j-1])) is swept by
    anti-diagonals k = i + j, each held as a dense (S, n) array indexed by i, all records at once.
    """
    out = np.zeros(len(p))
    for s in range(0, len(p), _CHUNK):
        out[s:s + _CHUNK] = _frechet_block(p[s:s + _CHUNK], q[s:s + _CHUNK])
    return out


def _frechet_block(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    n, S, _ = p.shape
    T = q.shape[1]
    # coordinates as (points, records) rows, so each diagonal's cells are contiguous blocks
    px, py = np.ascontiguousarray(p[..., 0].T), np.ascontiguousarray(p[..., 1].T)
    qx, qy = np.ascontiguousarray(q[..., 0].T), np.ascontiguousarray(q[..., 1].T)
    # diagonals k-2, k-1, k by row i; cells a diagonal never holds stay inf, and no read reaches
    # a stale row left by diagonal k-3
    bufs = [np.full((S, n), np.inf) for _ in range(3)]
    cell, dy, best = np.empty((S, n)), np.empty((S, n)), np.empty((S, n))  # written in place: no allocation
    for k in range(S + T - 1):
        i0, i1 = max(0, k - T + 1), min(k, S - 1)
        m = i1 - i0 + 1
        prev2, prev1, cur = bufs[(k - 2) % 3], bufs[(k - 1) % 3], bufs[k % 3]
        c, d = cell[:m], dy[:m]
        np.subtract(px[i0:i1 + 1], qx[k - i1:k - i0 + 1][::-1], out=c)  # q's rows j = k - i, a reversed view
        np.subtract(py[i0:i1 + 1], qy[k - i1:k - i0 + 1][::-1], out=d)
        np.multiply(c, c, out=c)
        np.multiply(d, d, out=d)
        np.add(c, d, out=c)  # squared distances: max/min commute with the square root
        if k == 0:
            cur[0] = c[0]
            continue
        lo = max(i0, 1)
        b = best[lo - i0:m]
        np.minimum(prev1[lo - 1:i1], prev2[lo - 1:i1], out=b)  # (i-1, j), (i-1, j-1)
        np.minimum(b, prev1[lo:i1 + 1], out=b)  # (i, j-1)
        if lo > i0:
            best[0] = prev1[0]  # row 0 has only (0, j-1)
        np.maximum(c, best[:m], out=cur[i0:i1 + 1])
    return np.sqrt(bufs[(S + T - 2) % 3][S - 1])
