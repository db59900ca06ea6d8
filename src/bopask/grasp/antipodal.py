"""Antipodal contact pairs, as SmartShopper's `find_antipodal_grasping_points` scores them, vectorised.

For a closing axis g (unit (3,)): keep points whose normal satisfies |n·g| ≥ normal_dot_min, split them
into a positive side (n·g > 0) and a negative side (n·g < 0), form every (negative, positive) pair and
score it by width feasibility × antipodality × parallelism. The contact vector d = p₊ − p₋ must point
along +g: outward normals then face away from each other, so the object lies between the fingers.
"""

from __future__ import annotations

import numpy as np


def fibonacci_hemisphere(n: int) -> np.ndarray:
    """n unit axes (n, 3) spread evenly over the upper hemisphere (an axis and its negation are one)."""
    i = np.arange(n) + 0.5
    z = 1 - i / n  # uniform in z over (0, 1] gives uniform area on the hemisphere
    phi = np.pi * (1 + 5**0.5) * i
    r = np.sqrt(1 - z**2)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], 1)


def farthest_points(points: np.ndarray, k: int, start: int = 0) -> np.ndarray:
    """Indices (≤ k,) of a farthest-point sample of points (M, 3), starting at index `start`."""
    k = min(k, len(points))
    chosen = [start]
    d = np.linalg.norm(points - points[start], axis=1)
    for _ in range(k - 1):
        j = int(np.argmax(d))
        chosen.append(j)
        d = np.minimum(d, np.linalg.norm(points - points[j], axis=1))
    return np.asarray(chosen, np.int64)


def pair_scores(p_neg: np.ndarray, n_neg: np.ndarray, p_pos: np.ndarray, n_pos: np.ndarray, g: np.ndarray,
                min_width_m: float, max_width_m: float) -> np.ndarray:
    """Scores (A, B) in [0, 1] of all pairs between A negative-side and B positive-side points.

    p_neg, n_neg: (A, 3) points [m] and unit outward normals; p_pos, n_pos: (B, 3); g: (3,) unit axis.
    score = [min_width ≤ |d| ≤ max_width] · max(0, −n₋·n₊) · max(0, d̂·g), d = p₊ − p₋.
    """
    d = p_pos[None, :, :] - p_neg[:, None, :]
    w = np.linalg.norm(d, axis=2)
    feasible = (w >= min_width_m) & (w <= max_width_m)
    antipodal = np.clip(-(n_neg @ n_pos.T), 0, 1)
    parallel = np.clip((d @ g) / np.maximum(w, 1e-12), 0, 1)
    return feasible * antipodal * parallel


def antipodal_pairs(points: np.ndarray, normals: np.ndarray, axes: np.ndarray, min_width_m: float,
                    max_width_m: float, rng: np.random.Generator, normal_dot_min: float = 0.95,
                    max_side: int = 128, per_axis: int = 6, good_ratio: float = 0.9,
                    average: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contact pairs over candidate closing axes.

    points, normals: (N, 3) [m] and unit outward normals; axes: (A, 3) unit closing axes.
    Per axis at most `max_side` points of each side are paired (a random subset); of the pairs scoring
    at least good_ratio × the axis' best, `per_axis` are taken by farthest-point sampling of their
    midpoints (spread over the contact region, out to its edges, where a hand of limited finger length
    can reach), or with `average` their mean pair is taken.
    Returns contacts (P, 2, 3) [m] (negative side first, i.e. the left finger), their normals (P, 2, 3)
    and pair scores (P,).
    """
    dots = normals @ axes.T  # (N, A)
    out_c, out_n, out_s = [], [], []
    for a in range(len(axes)):
        neg = np.flatnonzero(dots[:, a] <= -normal_dot_min)
        pos = np.flatnonzero(dots[:, a] >= normal_dot_min)
        if len(neg) == 0 or len(pos) == 0:
            continue
        if len(neg) > max_side:
            neg = np.sort(rng.choice(neg, max_side, replace=False))
        if len(pos) > max_side:
            pos = np.sort(rng.choice(pos, max_side, replace=False))
        s = pair_scores(points[neg], normals[neg], points[pos], normals[pos], axes[a], min_width_m, max_width_m)
        best = s.max()
        if best <= 0:
            continue
        ia, ib = np.nonzero(s >= good_ratio * best)
        if average:
            c = np.stack([points[neg[ia]].mean(0), points[pos[ib]].mean(0)])[None]
            n = np.stack([normals[neg[ia]].mean(0), normals[pos[ib]].mean(0)])[None]
            n /= np.linalg.norm(n, axis=2, keepdims=True)
            sc = s[ia, ib].mean()[None]
        else:
            mids = (points[neg[ia]] + points[pos[ib]]) / 2
            pick = farthest_points(mids, per_axis, int(rng.integers(len(ia))))
            ia, ib = ia[pick], ib[pick]
            c = np.stack([points[neg[ia]], points[pos[ib]]], 1)
            n = np.stack([normals[neg[ia]], normals[pos[ib]]], 1)
            sc = s[ia, ib]
        out_c.append(c)
        out_n.append(n)
        out_s.append(sc)
    if not out_c:
        return np.zeros((0, 2, 3)), np.zeros((0, 2, 3)), np.zeros(0)
    return np.concatenate(out_c), np.concatenate(out_n), np.concatenate(out_s)
