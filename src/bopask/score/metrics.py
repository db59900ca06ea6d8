"""SPEC "Scoring" metrics per sample, vectorised over all samples of one type.

Inputs are pixel points (u, v) [px]; percentages are 0–100. Each function returns per-sample arrays;
NaN marks a sample a mean leaves out (e.g. precision of an answer with no points).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from bopask.score.masks import points_hit_masks
from bopask.score.paths import discrete_frechet, resample_flat
from bopask.score.polygon import hull_iou

NCE_CAP = 10.0
NCE_SUCCESS = 2.0
TRAJ_TOL = 0.05  # of the image diagonal, for the start and the end point
TRAJ_SAMPLES = 50
BLOCKER_DILATION = 0.01  # of the image diagonal

# Grasp point orders (center, left base, right base, left tip, right tip) and their relabelings
_BASE_TIP = [0, 3, 4, 1, 2]
_LEFT_RIGHT = [0, 2, 1, 4, 3]
_BOTH = [0, 4, 3, 2, 1]


def pose_iou(pred: np.ndarray, gt: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """IoU (%) (n,) of the convex hulls of predicted pred (n, 8, 2) and GT gt (n, 8, 2) corners [px]; 0 where not valid."""
    iou = np.zeros(len(gt))
    if valid.any():
        iou[valid] = 100.0 * hull_iou(pred[valid], gt[valid])
    return iou


def _mean_dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sqrt(((a - b) ** 2).sum(axis=2)).mean(axis=1)


def _nce(errors: np.ndarray, gt: np.ndarray) -> np.ndarray:
    base = np.sqrt(((gt[:, 1] - gt[:, 2]) ** 2).sum(axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        nce = errors / base
    return np.where(np.isfinite(nce), np.minimum(nce, NCE_CAP), NCE_CAP)


def grasp_nce(pred_px: np.ndarray, gt_px: np.ndarray, image_size: np.ndarray) -> np.ndarray:
    """BOP-Ask's published NCE (n,): points (n, 5, 2) [px] as x/W, y/H; min over the base↔tip relabeling
    of the mean point error, ÷ the GT base-to-base distance, capped at 10. NaN predictions → 10."""
    wh = np.asarray(image_size, dtype=np.float64)[:, None, :]
    p, g = pred_px / wh, gt_px / wh
    e = np.minimum(_mean_dist(p, g), _mean_dist(p[:, _BASE_TIP], g))
    return _nce(e, g)


def grasp_nce_sym(pred_px: np.ndarray, gt_px: np.ndarray) -> np.ndarray:
    """NCE (n,) in pixels, minimised over base↔tip and left↔right (the grasp turned 180° about its
    approach axis) relabelings; NaN predictions → 10."""
    e = np.min([_mean_dist(pred_px[:, o], gt_px) for o in ([0, 1, 2, 3, 4], _BASE_TIP, _LEFT_RIGHT, _BOTH)],
               axis=0)
    return _nce(e, gt_px)


def trajectory_metrics(pred: Sequence[np.ndarray | None], gt: Sequence[np.ndarray],
                       image_size: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`trajectory_paths_metrics` of paths given one by one (None: no answer)."""
    def flat(paths: Sequence[np.ndarray | None]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        counts = np.array([-1 if p is None else len(p) for p in paths], dtype=np.int64)
        offsets = np.concatenate([[0], np.cumsum(np.maximum(counts, 0))[:-1]]).astype(np.int64)
        kept = [np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in paths if p is not None]
        return np.concatenate(kept) if kept else np.zeros((0, 2)), offsets, counts
    return trajectory_paths_metrics(*flat(pred), *flat(gt), image_size)


def _gather(points: np.ndarray, offsets: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """The rows of `points` that paths (offsets, counts ≥ 0) hold, path after path."""
    starts = np.cumsum(counts) - counts
    return points[np.repeat(offsets - starts, counts) + np.arange(int(counts.sum()))]


def trajectory_paths_metrics(pred_px: np.ndarray, pred_offsets: np.ndarray, pred_counts: np.ndarray,
                             gt_px: np.ndarray, gt_offsets: np.ndarray, gt_counts: np.ndarray,
                             image_size: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Success (%) (n,): first point within 5% of the image diagonal of the GT start and last point
    within that of the GT end; Fréchet distance [px] (n,) after resampling both paths to 50 points
    (NaN for an answer with < 2 points). Path i of pred holds pred_px[pred_offsets[i]:][:pred_counts[i]]
    [px] (a count < 0: no answer), as does gt's (≥ 1 point each)."""
    n = len(gt_counts)
    sr, dist = np.zeros(n), np.full(n, np.nan)
    idx = np.flatnonzero(pred_counts >= 2)
    if not len(idx):
        return sr, dist
    pc, gc = pred_counts[idx], gt_counts[idx]
    P, G = _gather(pred_px, pred_offsets[idx], pc), _gather(gt_px, gt_offsets[idx], gc)
    tol = TRAJ_TOL * np.hypot(image_size[idx, 0], image_size[idx, 1])
    p0, g0 = np.cumsum(pc) - pc, np.cumsum(gc) - gc
    first, last = P[p0], P[p0 + pc - 1]
    hit = (np.hypot(*(first - G[g0]).T) <= tol) & (np.hypot(*(last - G[g0 + gc - 1]).T) <= tol)
    sr[idx] = 100.0 * hit
    dist[idx] = discrete_frechet(resample_flat(P, pc, TRAJ_SAMPLES), resample_flat(G, gc, TRAJ_SAMPLES))
    return sr, dist


def rearrangement_metrics(pred: Sequence[np.ndarray], blockers: Sequence[Sequence[dict]],
                          image_size: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Recall and precision (%) (n,) of predicted points (k_i, 2) [px] against each sample's blockers
    (their `mask_rle`, dilated by 1% of the image diagonal). Recall is NaN without blockers,
    precision NaN without predicted points."""
    n = len(pred)
    npt = np.fromiter(map(len, pred), dtype=np.int64, count=n)
    nb = np.fromiter(map(len, blockers), dtype=np.int64, count=n)
    point_base = np.concatenate([[0], np.cumsum(npt)])
    blk_base = np.concatenate([[0], np.cumsum(nb)])
    rles = [b["mask_rle"] for blk in blockers for b in blk]
    pts = np.concatenate([np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in pred]) if n else np.zeros((0, 2))
    r = BLOCKER_DILATION * np.hypot(image_size[:, 0], image_size[:, 1]) if n else np.zeros(0)
    # one query per (record, its point k, its blocker j), k-major as the records list them
    q_point = np.repeat(np.arange(int(point_base[-1])), np.repeat(nb, npt))
    q_rec = np.repeat(np.arange(n), npt * nb)
    q_first = np.repeat(np.cumsum(npt * nb) - npt * nb, npt * nb)
    q_mask = blk_base[q_rec] + (np.arange(len(q_rec)) - q_first) % np.maximum(nb[q_rec], 1)
    hit = points_hit_masks(pts[q_point], q_mask, rles, r[q_rec])
    blocker_hit = np.zeros(len(rles), dtype=bool)
    np.logical_or.at(blocker_hit, q_mask[hit], True)
    point_hit = np.zeros(int(point_base[-1]), dtype=bool)
    np.logical_or.at(point_hit, q_point[hit], True)
    hb = np.bincount(np.repeat(np.arange(n), nb), weights=blocker_hit, minlength=n)
    hp = np.bincount(np.repeat(np.arange(n), npt), weights=point_hit, minlength=n)
    recall = np.where(nb > 0, 100.0 * hb / np.maximum(nb, 1), np.nan)
    precision = np.where(npt > 0, 100.0 * hp / np.maximum(npt, 1), np.nan)
    return recall, precision


def label_accuracy(pred: Sequence[bool | None], gt: Sequence[bool]) -> np.ndarray:
    """Accuracy (%) (n,) of yes/no answers; an unreadable answer (None) is wrong."""
    return np.array([100.0 if p is not None and p == g else 0.0 for p, g in zip(pred, gt, strict=True)])
