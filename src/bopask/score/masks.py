"""COCO RLE masks without decoding pixels: batched run decoding and hits of disk-dilated masks.

A mask is a pycocotools RLE `{"size": [H, W], "counts": str | list[int]}`: alternating run lengths
of 0s and 1s (0s first) over the column-major pixel order; compressed strings use pycocotools' 6-bit
code with counts[m] stored relative to counts[m - 2] for m > 2. Pixel (row r, column c) sits at
(u, v) = (c, r) [px], as SPEC's pixel convention.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

_PAIR_CHUNK = 65536  # (point, mask) pairs per block: bounds the (pairs, columns) interval arrays


def decode_counts(rles: Sequence[dict]) -> list[np.ndarray]:
    """Run lengths (int64 arrays) of each RLE; compressed strings are decoded all at once."""
    out: list[np.ndarray | None] = [None] * len(rles)
    strs = [(i, r["counts"]) for i, r in enumerate(rles) if isinstance(r["counts"], (str, bytes))]
    for i, r in enumerate(rles):
        if not isinstance(r["counts"], (str, bytes)):
            out[i] = np.asarray(r["counts"], dtype=np.int64)
    if strs:
        for (i, _), counts in zip(strs, _decode_strings([s for _, s in strs]), strict=True):
            out[i] = counts
    return out  # type: ignore[return-value]


def _decode_strings(strings: list[str | bytes]) -> list[np.ndarray]:
    raw = [s.encode("ascii") if isinstance(s, str) else s for s in strings]
    lens = np.fromiter((len(s) for s in raw), dtype=np.int64, count=len(raw))
    if lens.sum() == 0:
        return [np.zeros(0, dtype=np.int64) for _ in raw]
    c = np.frombuffer(b"".join(raw), dtype=np.uint8).astype(np.int64) - 48
    end = (c & 0x20) == 0  # a count's last character
    gstart = np.concatenate([[0], np.flatnonzero(end)[:-1] + 1])  # first character of each count
    gid = np.cumsum(end) - end  # count index of each character
    k = np.arange(len(c)) - gstart[gid]
    x = np.add.reduceat((c & 0x1F) << (5 * k), gstart)
    kend = k[end] + 1
    x = np.where((c[end] & 0x10) != 0, x - (np.int64(1) << (5 * kend)), x)  # sign of the last 5-bit group
    sid = np.repeat(np.arange(len(raw)), lens)[end]  # string of each count
    nper = np.bincount(sid, minlength=len(raw))
    first = np.concatenate([[0], np.cumsum(nper)[:-1]])
    m = np.arange(len(x)) - first[sid]
    # counts[m] = x[m] + counts[m - 2] for m > 2: prefix sums along the odd chain and the even chain from m = 2
    chain = np.where(m == 0, 0, np.where(m % 2 == 1, 1, 2))
    key = sid * 3 + chain
    order = np.argsort(key, kind="stable")
    xs = x[order]
    ks = key[order]
    cs = np.cumsum(xs)
    seg_start = np.concatenate([[True], ks[1:] != ks[:-1]])
    base = np.maximum.accumulate(np.where(seg_start, np.arange(len(xs)), 0))
    prefix = cs - cs[base] + xs[base]
    counts = np.empty_like(x)
    counts[order] = prefix
    return np.split(counts, np.cumsum(nper)[:-1])


def points_hit_masks(uv_px: np.ndarray, mask_index: np.ndarray, rles: Sequence[dict],
                     radius_px: np.ndarray) -> np.ndarray:
    """Whether each query point lies within `radius_px` of a foreground pixel of its mask.

    uv_px (n, 2) [px]; mask_index (n,) into `rles`; radius_px (n,) [px] (the dilation radius).
    → (n,) bool. Pixels are tested at their centres (c, r); masks are never decoded to images.
    """
    n = len(uv_px)
    hit = np.zeros(n, dtype=bool)
    if n == 0 or len(rles) == 0:
        return hit
    rles, unique_of = _unique_masks(rles)
    mask_index = unique_of[np.asarray(mask_index, dtype=np.int64)]
    counts = decode_counts(rles)
    sizes = np.array([r["size"] for r in rles], dtype=np.int64).reshape(-1, 2)  # (H, W)
    area = sizes[:, 0] * sizes[:, 1]
    nruns = np.fromiter((len(cn) for cn in counts), dtype=np.int64, count=len(counts))
    offset = np.concatenate([[0], np.cumsum(area + 1)[:-1]])  # masks laid end to end, one apart
    ends = np.concatenate([np.cumsum(cn) + o for cn, o in zip(counts, offset, strict=True)]) if nruns.sum() \
        else np.zeros(0, dtype=np.int64)
    first_run = np.concatenate([[0], np.cumsum(nruns)[:-1]])
    for s in range(0, n, _PAIR_CHUNK):
        sl = slice(s, s + _PAIR_CHUNK)
        hit[sl] = _hits(np.asarray(uv_px[sl], dtype=np.float64), np.asarray(mask_index[sl]),
                        np.asarray(radius_px[sl], dtype=np.float64), sizes, offset, ends, first_run, nruns)
    return hit


def _unique_masks(rles: Sequence[dict]) -> tuple[list[dict], np.ndarray]:
    """The distinct masks (compressed ones by their string and size; others each their own) and the
    index (len(rles),) of each mask among them: an image's masks recur in many of its questions."""
    first: dict[tuple, int] = {}
    unique: list[dict] = []
    index = np.empty(len(rles), dtype=np.int64)
    for i, r in enumerate(rles):
        c = r["counts"]
        key = (c, tuple(r["size"])) if isinstance(c, (str, bytes)) else (i,)
        k = first.get(key)
        if k is None:
            k = first[key] = len(unique)
            unique.append(r)
        index[i] = k
    return unique, index


def _hits(uv: np.ndarray, mi: np.ndarray, rad: np.ndarray, sizes: np.ndarray, offset: np.ndarray,
          ends: np.ndarray, first_run: np.ndarray, nruns: np.ndarray) -> np.ndarray:
    ok = np.isfinite(uv).all(axis=1) & np.isfinite(rad)
    uv, rad = np.where(ok[:, None], uv, -1e9), np.where(ok, rad, 0.0)
    H, W = sizes[mi, 0], sizes[mi, 1]
    ncols = 2 * int(np.ceil(rad.max(initial=0.0))) + 2
    c = np.ceil(uv[:, 0] - rad)[:, None] + np.arange(ncols)[None, :]  # candidate columns
    dx = c - uv[:, :1]
    h2 = rad[:, None] ** 2 - dx ** 2
    h = np.sqrt(np.maximum(h2, 0.0))
    lo = np.maximum(np.ceil(uv[:, 1:] - h), 0)
    hi = np.minimum(np.floor(uv[:, 1:] + h), (H - 1)[:, None])
    valid = (h2 >= 0) & (c >= 0) & (c < W[:, None]) & (lo <= hi) & ok[:, None]
    a = (offset[mi][:, None] + c * H[:, None] + lo).astype(np.int64)
    b = (offset[mi][:, None] + c * H[:, None] + hi).astype(np.int64)
    r = np.searchsorted(ends, a, side="right")  # run holding a (runs end at `ends`, exclusive)
    m = r - first_run[mi][:, None]  # its index within its mask: odd = foreground
    in_fg = (m % 2) == 1
    nxt_fg_start = ends[np.minimum(r, len(ends) - 1)]
    reaches_fg = (m + 1 < nruns[mi][:, None]) & (nxt_fg_start <= b)
    return (valid & (in_fg | reaches_fg)).any(axis=1)
