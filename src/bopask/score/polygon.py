"""Batched convex-hull IoU of 2D point sets (pose scoring), in plain numpy.

Hulls of small point sets (P ≤ ~16) by the edge test (a directed pair is a hull edge when no point
lies to its right), intersections by Sutherland–Hodgman clipping of one convex polygon by the
other's edges, all records at once. Polygons are kept as fixed-size vertex arrays padded by
repeating a vertex: zero-length edges add no area and clip nothing.
"""

from __future__ import annotations

import numpy as np

_CHUNK = 8192  # records per block: bounds the (n, P, P, P) edge-test array


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z of (a − o) × (b − o), broadcast over leading axes; o, a, b (..., 2)."""
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0])


def convex_hulls(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise (in x-right, y-up terms) convex hulls of n point sets, by gift wrapping.

    points (n, P, 2) → (n, P, 2): each set's hull vertices in order from its leftmost point, padded by
    repeating that first vertex. Degenerate sets (collinear, coincident) give zero-area hulls.
    """
    n, P, _ = points.shape
    X, Y = np.ascontiguousarray(points[..., 0].T), np.ascontiguousarray(points[..., 1].T)  # (P, n): rows contiguous
    first = np.argmin(points[..., 0], axis=1)
    sx, sy = X[first, np.arange(n)], Y[first, np.arange(n)]
    hull = np.empty_like(points)
    hull[:, 0, 0], hull[:, 0, 1] = cx, cy = sx, sy
    done = np.zeros(n, dtype=bool)
    for step in range(1, P):
        bx, by = cx.copy(), cy.copy()
        best_d = np.zeros(n)
        for j in range(P):
            qx, qy = X[j], Y[j]
            cr = (bx - cx) * (qy - cy) - (by - cy) * (qx - cx)  # _cross(cur, best, cand)
            d = (qx - cx) ** 2 + (qy - cy) ** 2
            take = (best_d == 0) & (d > 0) | (cr < 0) | (cr == 0) & (d > best_d)
            bx, by = np.where(take, qx, bx), np.where(take, qy, by)
            best_d = np.where(take, d, best_d)
        done |= (best_d == 0) | ((bx == sx) & (by == sy))
        cx, cy = np.where(done, sx, bx), np.where(done, sy, by)
        hull[:, step, 0], hull[:, step, 1] = cx, cy
    return hull


def polygon_areas(poly: np.ndarray) -> np.ndarray:
    """Shoelace areas (n,) of closed polygons (n, M, 2), signed (+ for counter-clockwise in x-right, y-up)."""
    x, y = poly[..., 0], poly[..., 1]
    return 0.5 * (x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y).sum(axis=1)


def _clip(subject: np.ndarray, a: np.ndarray, b: np.ndarray, keep: int) -> tuple[np.ndarray, np.ndarray]:
    """Clip convex polygons (n, M, 2) to the left half-planes of edges a→b (n, 2); → (n, keep, 2), non-empty (n,)."""
    nxt = np.roll(subject, -1, axis=1)
    c0 = _cross(a[:, None, :], b[:, None, :], subject)
    c1 = np.roll(c0, -1, axis=1)
    in0, in1 = c0 >= 0, c1 >= 0
    cross_edge = in0 != in1
    t = np.where(cross_edge, c0 / np.where(cross_edge, c0 - c1, 1.0), 0.0)
    inter = subject + t[..., None] * (nxt - subject)
    repeated = np.all(subject == nxt, axis=-1)  # padding: the next slot carries this vertex
    cand = np.stack([subject, inter], axis=2).reshape(len(subject), -1, 2)  # (n, 2M, 2)
    mask = np.stack([in0 & ~repeated, cross_edge], axis=2).reshape(len(subject), -1)
    pos = np.cumsum(mask, axis=1) - 1
    cnt = np.minimum(pos[:, -1] + 1, keep)
    sel = mask & (pos < keep)
    out = np.empty((len(subject), keep, 2))
    first = np.take_along_axis(cand, np.argmax(mask, axis=1)[:, None, None], axis=1)
    out[:] = first  # padding: the first kept vertex, repeated
    r, c = np.nonzero(sel)
    out[r, pos[r, c]] = cand[r, c]
    return out, cnt > 0


def hull_iou(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """IoU (n,) in [0, 1] of the convex hulls of point sets pred (n, P, 2) and gt (n, Q, 2) [px].

    Zero where the union has no area or a coordinate is not finite.
    """
    pred, gt = np.asarray(pred, dtype=np.float64), np.asarray(gt, dtype=np.float64)
    out = np.zeros(len(pred))
    for s in range(0, len(pred), _CHUNK):
        out[s:s + _CHUNK] = _hull_iou_block(pred[s:s + _CHUNK], gt[s:s + _CHUNK])
    return out


def _hull_iou_block(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    ok = np.isfinite(pred).all(axis=(1, 2)) & np.isfinite(gt).all(axis=(1, 2))
    pred, gt = np.where(ok[:, None, None], pred, 0.0), np.where(ok[:, None, None], gt, 0.0)
    hp, hg = convex_hulls(pred), convex_hulls(gt)
    area_p, area_g = np.abs(polygon_areas(hp)), np.abs(polygon_areas(hg))
    keep = hp.shape[1] + hg.shape[1]  # a convex P-gon clipped by a convex Q-gon has ≤ P + Q vertices
    poly = hp
    alive = np.ones(len(pred), dtype=bool)
    for e in range(hg.shape[1]):
        poly, nonempty = _clip(poly, hg[:, e], hg[:, (e + 1) % hg.shape[1]], keep)
        alive &= nonempty
    inter = np.where(alive, np.abs(polygon_areas(poly)), 0.0)
    union = area_p + area_g - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(ok & (union > 0), inter / np.where(union > 0, union, 1.0), 0.0)
    return np.clip(iou, 0.0, 1.0)
