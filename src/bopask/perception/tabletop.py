"""Objects on a table without any mask: the classic table-top segmentation of one RGB-D view.

Pipeline: the support plane (the world frame, z up, z = 0 the table) → the table's own noise measured
against range → pixels standing above the table by more than that noise, over the table's footprint →
Euclidean clustering on the organised cloud (neighbouring pixels join when their 3-D gap is that of one
continuous surface) → each cluster split where a colour edge and a surface crease meet (touching objects)
→ parts that are mostly enclosed by one other part (a label, a print) merged back into it → each part grown
over the pixels it touches that lie within the table's noise but not in the table's colour (an object whose
depth the sensor flattened into the table, a cup's inside) → clusters too
small, too flat or too large to be an object dropped → ids 1..N left to right in the image.

Every threshold follows from the sensor's measured noise, the camera's pixel footprint at that range or
an object's physical size; none from the frames it was tried on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage, sparse
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, Delaunay

from bopask.geometry import depth_to_points_image, transform_points
from bopask.perception.appearance import cielab
from bopask.perception.cloud import valid_depth


@dataclass(frozen=True)
class TabletopConfig:
    """Parameters of the mask-free segmentation (lengths in metres)."""

    band_m: float = 0.02  # pixels this close to the plane sample the table's own noise
    noise_sigmas: float = 4.0  # above the table by this many σ of its noise (at that range) is an object
    min_above_m: float = 0.004  # floor of that threshold: smoothed or hole-filled depth ramps up to it at edges
    max_height_m: float = 0.5  # higher than this over the table is not on it (a shelf, a person, a wall)
    footprint_cell_m: float = 0.01  # grid on the table plane for its footprint
    cluster_tolerance_m: float = 0.015  # Euclidean clustering: neighbours closer than this (plus noise) join
    jump_footprints: float = 4.0  # a depth step: a 3-D gap over this many pixel footprints (z/f; a surface
    #                               up to 76° from facing the camera has smaller ones) ...
    jump_sigmas: float = 3.0  # ... plus this many σ of the depth noise at that range (also added to the above)
    colour_edge: float = 3.0  # a colour edge: ΔE (CIELAB) this many times the image's median neighbour ΔE ...
    min_colour_edge: float = 8.0  # ... and at least this (a clearly visible difference, not sensor noise)
    colour_baseline_px: int = 1  # colours compared this many pixels beyond each side of a pixel pair (blurred edges)
    lightness_weight: float = 0.3  # of CIELAB's L in that ΔE: shading changes lightness, not hue
    crease_deg: float = 20.0  # a colour edge splits only at a depth step or where the surface bends this much
    split_prominence_m: float = 0.02  # a touching object's top stands this far above the saddle joining it
    split_step_m: float = 0.005  # height levels of that search (finer than the prominence)
    seed_share: float = 0.25  # a peak holds a colour piece of which it covers this share
    band_px: int = 2  # a piece no peak reaches and thinner than twice this is an outline's band, not an object
    parted_fraction: float = 0.4  # ... nor one with less of its border near steps or concave creases
    enclosed_fraction: float = 0.3  # a part with less of its border on the background is a detail of its neighbour
    table_colour_pct: float = 90.0  # the table's colour spread: this percentile of its pixels' ΔE to its median ...
    table_colour_factor: float = 1.5  # ... times this: a pixel farther from the table's colour is an object's
    min_area_m2: float = 6e-4  # an object covers at least this much (2.5 × 2.5 cm) as seen from the camera
    min_object_height_m: float = 0.01  # a cluster lower than this is a stain or a sheet on the table, not an object
    max_extent_m: float = 0.6  # a cluster wider than this (its diagonal) is furniture, not an object
    min_inside_table: float = 0.5  # of a cluster's pixels over the table's footprint
    max_frame_outline: float = 0.2  # of a cluster's outline on the image frame: more is mostly out of view


@dataclass
class TabletopSegments:
    """Instance ids (H, W) uint16 (0 = background, 1..N left to right) and what the segmentation measured."""

    instance_mask: np.ndarray
    noise_m_at_1m: float  # σ of the table's height noise at 1 m range [m] (σ grows with range²)
    dropped: dict[str, int]  # clusters rejected, by reason


def _normals_image(points: np.ndarray) -> np.ndarray:
    """Unit normals (H, W, 3) of an organised cloud (H, W, 3) [m] (NaN invalid), from the cross product of its
    smoothed image gradients, facing the camera."""
    P = np.nan_to_num(points)
    P = ndimage.uniform_filter(P, size=(5, 5, 1))
    du, dv = np.gradient(P, axis=1), np.gradient(P, axis=0)
    n = np.cross(du, dv)
    n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)
    n[np.einsum("ijk,ijk->ij", n, P) > 0] *= -1
    return n


def _table_hull(xy: np.ndarray, cell_m: float) -> Delaunay | None:
    """The convex footprint (a Delaunay of its hull) of the largest connected patch of table points xy (N, 2) [m]."""
    if len(xy) < 3:
        return None
    ij = np.floor((xy - xy.min(0)) / cell_m).astype(np.int64)
    occ = np.zeros(ij.max(0) + 1, bool)
    occ[ij[:, 0], ij[:, 1]] = True
    lab, k = ndimage.label(ndimage.binary_closing(occ, iterations=2), np.ones((3, 3)))
    if k == 0:
        return None
    big = np.argmax(np.bincount(lab.ravel())[1:]) + 1
    pts = xy[lab[ij[:, 0], ij[:, 1]] == big]
    if len(pts) < 3:
        return None
    return Delaunay(pts[ConvexHull(pts).vertices])


def _edges(shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Flat pixel indices (E,), (E,) of every right and down 4-neighbour pair of an (H, W) image."""
    idx = np.arange(shape[0] * shape[1]).reshape(shape)
    a = np.concatenate([idx[:, :-1].ravel(), idx[:-1, :].ravel()])
    b = np.concatenate([idx[:, 1:].ravel(), idx[1:, :].ravel()])
    return a, b


def _edges_across(shape: tuple[int, int], d: int) -> tuple[np.ndarray, np.ndarray]:
    """Flat pixel indices (E,), (E,) d pixels before and after each pair of `_edges` (same order) along its
    direction, clamped to the image: the two sides of a blurred edge that the pair straddles."""
    H, W = shape
    vv, uu = np.indices(shape)
    lo_u, hi_u = np.maximum(uu[:, :-1] - d, 0), np.minimum(uu[:, 1:] + d, W - 1)
    lo_v, hi_v = np.maximum(vv[:-1, :] - d, 0), np.minimum(vv[1:, :] + d, H - 1)
    a = np.concatenate([(vv[:, :-1] * W + lo_u).ravel(), (lo_v * W + uu[:-1, :]).ravel()])
    b = np.concatenate([(vv[:, 1:] * W + hi_u).ravel(), (hi_v * W + uu[1:, :]).ravel()])
    return a, b


def _components(n: int, a: np.ndarray, b: np.ndarray, keep: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """Component label (n,) int (-1 off `nodes`) of the graph on n pixels with the edges a[keep]–b[keep]."""
    g = sparse.coo_matrix((np.ones(int(keep.sum()), np.int8), (a[keep], b[keep])), shape=(n, n))
    _, lab = connected_components(g, directed=False)
    return np.where(nodes, lab, -1)


def _merge_details(part: np.ndarray, cluster: np.ndarray, a: np.ndarray, b: np.ndarray, fg: np.ndarray,
                   small_px: np.ndarray, enclosed_fraction: float) -> np.ndarray:
    """Merge each colour part that is a detail of a neighbouring part of the same cluster (fewer pixels than
    small_px (n,) at its pixels, or less than enclosed_fraction of its border outside its cluster) into the
    neighbour it shares the most border with, smallest first. part, cluster (n,) int (-1 = background)."""
    touch = fg[a] | fg[b]
    a, b = a[touch], b[touch]
    ids, r = np.unique(part[fg], return_inverse=True)
    reg = np.full(len(part), -1)
    reg[fg] = r
    ra, rb = reg[a], reg[b]
    inner = (ra >= 0) & (rb >= 0) & (ra != rb) & (cluster[a] == cluster[b])
    border = (ra != rb) & ~inner
    size = np.bincount(r, minlength=len(ids)).astype(np.int64)
    outer = (np.bincount(ra[border & (ra >= 0)], minlength=len(ids))
             + np.bincount(rb[border & (rb >= 0)], minlength=len(ids)))
    small = np.zeros(len(ids))
    np.maximum.at(small, r, small_px[fg])
    key, cnt = np.unique(np.sort(np.stack([ra[inner], rb[inner]], 1), axis=1), axis=0, return_counts=True)
    nbr: list[dict[int, int]] = [{} for _ in ids]
    for (i, j), c in zip(key.tolist(), cnt.tolist(), strict=True):
        nbr[i][j] = nbr[j].get(i, 0) + c
        nbr[j][i] = nbr[i][j]
    into = np.arange(len(ids))
    changed = True
    while changed:
        changed = False
        for i in np.argsort(size, kind="stable"):
            if into[i] != i or not nbr[i]:
                continue
            inn = sum(nbr[i].values())
            if size[i] >= small[i] and outer[i] >= enclosed_fraction * (outer[i] + inn):
                continue
            j = max(nbr[i], key=lambda k: (nbr[i][k], -k))
            into[i], size[j], outer[j] = j, size[j] + size[i], outer[j] + outer[i]
            for k, c in nbr[i].items():
                del nbr[k][i]
                if k != j:
                    nbr[j][k] = nbr[j].get(k, 0) + c
                    nbr[k][j] = nbr[j][k]
            nbr[i] = {}
            changed = True
    root = into.copy()
    while np.any(root[root] != root):
        root = root[root]
    out = np.full(len(part), -1)
    out[fg] = root[r]
    return out


def segment_tabletop(rgb: np.ndarray, depth_m: np.ndarray, K: np.ndarray, T_world_from_cam: np.ndarray,
                     cfg: TabletopConfig | None = None) -> TabletopSegments:
    """Instance mask of the objects standing on the table of one view.

    rgb (H, W, 3) uint8; depth_m (H, W) [m] (0/NaN invalid); K (3, 3) [px]; T_world_from_cam (4, 4) [m] with
    z = 0 the table and z up (as `world` estimates it).
    """
    cfg = cfg or TabletopConfig()
    H, W = depth_m.shape
    ok = valid_depth(depth_m)
    P = depth_to_points_image(depth_m, K)
    z = np.where(ok, depth_m, np.nan).astype(np.float64)
    world = np.full((H, W, 3), np.nan)
    world[ok] = transform_points(T_world_from_cam, P[ok])
    h = world[..., 2]
    band = ok & (np.abs(np.nan_to_num(h, nan=1.0)) < cfg.band_m)
    # The table's height noise σ = s · range² (RGB-D depth noise grows with range squared), s robustly measured.
    s = 1.4826 * float(np.median(np.abs(h[band]) / z[band] ** 2)) if band.any() else 0.0
    thr = np.maximum(cfg.min_above_m, cfg.noise_sigmas * s * np.nan_to_num(z) ** 2)
    table = band & (np.abs(np.nan_to_num(h)) < thr)
    hull = _table_hull(world[table][:, :2], cfg.footprint_cell_m)
    over = np.zeros((H, W), bool)
    if hull is not None:
        over[ok] = hull.find_simplex(world[ok][:, :2]) >= 0
    hv = np.nan_to_num(h, nan=-1.0)
    # Only what stands over the table's footprint: clutter beyond its edge must not join an object touching it.
    fg = ok & (hv > thr) & (hv < cfg.max_height_m) & over
    n = H * W
    a, b = _edges((H, W))
    fgf = fg.ravel()
    both = fgf[a] & fgf[b]
    Pf, zf = P.reshape(-1, 3), np.nan_to_num(z).ravel()
    gap = np.linalg.norm(Pf[a] - Pf[b], axis=1)
    zab = np.maximum(zf[a], zf[b])
    f = float(min(K[0, 0], K[1, 1]))
    noise = cfg.jump_sigmas * s * zab**2
    near = both & (gap < cfg.cluster_tolerance_m + noise)
    cluster = _components(n, a, b, near, fgf)
    # Touching objects: cut where a clear colour edge meets a depth step or a concave crease of the surface.
    step = gap > cfg.jump_footprints * zab / f + noise
    lab = ndimage.uniform_filter(cielab(rgb), size=(3, 3, 1)).reshape(-1, 3)
    # Shading changes lightness across one surface (a bowl's lit inside, its shaded outside), hue much less.
    wa, wb = _edges_across((H, W), cfg.colour_baseline_px)
    dE = np.linalg.norm((lab[wa] - lab[wb]) * np.array([cfg.lightness_weight, 1.0, 1.0], np.float32), axis=1)
    smooth = near & ~step
    cthr = max(cfg.min_colour_edge, cfg.colour_edge * float(np.median(dE[smooth])) if smooth.any() else 0.0)
    nrm = _normals_image(P).reshape(-1, 3)
    # Concave (LCCP's test: (n_a − n_b)·(p_a − p_b) < 0) where touching objects meet; a rim or box edge is convex.
    bend = np.einsum("ij,ij->i", nrm[a], nrm[b]) < np.cos(np.radians(cfg.crease_deg))
    crease = bend & (np.einsum("ij,ij->i", nrm[a] - nrm[b], Pf[a] - Pf[b]) < 0)
    part = _components(n, a, b, near & ~((dE > cthr) & (step | crease)), fgf)
    # Pixel footprint area (z/f)² → the pixel count of the smallest object at each cluster's range.
    cl_ids, cl_inv = np.unique(cluster[fgf], return_inverse=True)
    cl_z = ndimage.median(zf[fgf], cl_inv, np.arange(len(cl_ids))) if len(cl_ids) else np.zeros(0)
    small_px = np.zeros(n + 1)
    small_px[cl_ids] = cfg.min_area_m2 / (np.asarray(cl_z) / f) ** 2
    part = _merge_details(part, cluster, a, b, fgf, small_px[cluster], cfg.enclosed_fraction)
    same = near & (dE <= cthr) & ~step
    rough = np.zeros(n, bool)
    rough[a[near & (step | crease)]] = True
    rough[b[near & (step | crease)]] = True
    rough = ndimage.binary_dilation(rough.reshape(H, W), iterations=cfg.band_px)
    part = _split_peaks(part.reshape(H, W), np.nan_to_num(h), small_px[cluster].reshape(H, W),
                        (same[:H * (W - 1)].reshape(H, W - 1), same[H * (W - 1):].reshape(H - 1, W)), rough, cfg)
    # Low or flat parts of an object (a banana's flank, a cup's inside) lie within the table's noise band but
    # not in its colour: they join the part they touch without a colour edge.
    if table.any():
        wlab = lab * np.array([cfg.lightness_weight, 1.0, 1.0], np.float32)
        dist = np.linalg.norm(wlab - np.median(wlab[table.ravel()], axis=0), axis=1)
        tspread = float(np.percentile(dist[table.ravel()], cfg.table_colour_pct))
        cand = ok.ravel() & over.ravel() & ~fgf & (np.nan_to_num(h, nan=-1.0).ravel() > -cfg.band_m) \
            & (dist > max(cfg.table_colour_factor * tspread, cfg.min_colour_edge))
        part = _grow_by_colour(part.ravel(), cand, a, b, dE <= cthr).reshape(H, W)
    return _finish(part, world, z, over, f, cfg, s)


def _grow_by_colour(part: np.ndarray, cand: np.ndarray, a: np.ndarray, b: np.ndarray, same: np.ndarray) -> np.ndarray:
    """Parts (n,) int (-1 background) grown over candidate pixels cand (n,) bool: each 4-connected piece of
    candidates, linked where `same` (E,) (no colour edge between the pair a–b), joins the part it borders by
    the most such links; pieces bordering no part stay background."""
    n = len(part)
    piece = _components(n, a, b, same & cand[a] & cand[b], cand)
    ab = same & ((cand[a] & (part[b] >= 0)) | (cand[b] & (part[a] >= 0)))
    pc = np.where(cand[a[ab]], piece[a[ab]], piece[b[ab]])
    pp = np.where(cand[a[ab]], part[b[ab]], part[a[ab]])
    if len(pc) == 0:
        return part
    key, cnt = np.unique(np.stack([pc, pp], 1), axis=0, return_counts=True)
    # Per piece, the part with the most links (ties: the lower id).
    order = np.lexsort((key[:, 1], -cnt, key[:, 0]))
    key = key[order]
    first = np.r_[True, key[1:, 0] != key[:-1, 0]]
    lut = np.full(n, -1)
    lut[key[first, 0]] = key[first, 1]
    out = part.copy()
    grow = cand & (lut[np.maximum(piece, 0)] >= 0)
    out[grow] = lut[piece[grow]]
    return out


def _split_peaks(part: np.ndarray, h: np.ndarray, min_px: np.ndarray, same: tuple[np.ndarray, np.ndarray],
                 rough: np.ndarray, cfg: TabletopConfig) -> np.ndarray:
    """Parts (H, W) int (-1 background) split where they hold several height peaks (touching objects of
    one colour or without a clear edge): a coarse watershed of the height h (H, W) [m] over the table, seeded
    by the pieces of a part that stand alone above some level and rise split_prominence_m above it, each of
    at least min_px (H, W) pixels; the pieces are split again until none holds two peaks. same ((H, W-1),
    (H-1, W)) bool: right and down neighbours of one surface without a colour edge between them, the paths
    along which a peak's basin grows; rough (H, W) bool: pixels near a depth step or a concave crease (see
    `_peak_seeds`).
    """
    out = part.copy()
    nxt = int(part.max()) + 1
    todo = [(sl, out[sl] == pid) for pid, sl in enumerate(ndimage.find_objects(part + 1)) if sl is not None]
    while todo:
        sl, m = todo.pop()
        hh = np.where(m, h[sl], -np.inf)
        ys, xs = sl
        links = (same[0][ys, xs.start:xs.stop - 1], same[1][ys.start:ys.stop - 1, xs])
        seeds = _peak_seeds(hh, m, float(np.median(min_px[sl][m])), links, rough[sl], cfg)
        if seeds is None:
            continue
        sub = out[sl]
        for j, lab_id in enumerate(np.unique(seeds[m])):
            piece = m & (seeds == lab_id)
            if j:
                sub[piece] = nxt
                nxt += 1
            todo.append((sl, piece))
    return out


def _linked_components(nodes: np.ndarray, links: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """Component label (h, w) int (-1 off nodes) of the pixels nodes (h, w) bool joined by the right/down
    links (h, w-1), (h-1, w) bool."""
    hgt, wid = nodes.shape
    idx = np.arange(hgt * wid).reshape(hgt, wid)
    lh = links[0] & nodes[:, :-1] & nodes[:, 1:]
    lv = links[1] & nodes[:-1, :] & nodes[1:, :]
    a = np.concatenate([idx[:, :-1][lh], idx[:-1, :][lv]])
    b = np.concatenate([idx[:, 1:][lh], idx[1:, :][lv]])
    return _components(hgt * wid, a, b, np.ones(len(a), bool), nodes.ravel()).reshape(hgt, wid)


def _peak_seeds(hh: np.ndarray, m: np.ndarray, need: float, links: tuple[np.ndarray, np.ndarray],
                rough: np.ndarray, cfg: TabletopConfig) -> np.ndarray | None:
    """Labels (h, w) of a part m's pixels by the peak they drain to, or None when it holds one peak.
    hh (h, w) [m]: heights, -inf off the part; need: pixels a peak must cover above its saddle level; links,
    rough: the colour-continuous neighbour pairs and the rough pixels of `_split_peaks`."""
    for level in np.arange(np.percentile(hh[m], 2), np.percentile(hh[m], 98), cfg.split_step_m):
        lab, k = ndimage.label(hh > level, np.ones((3, 3)))
        if k < 2:
            continue
        size = np.bincount(lab.ravel(), None, k + 1)[1:]
        top = np.asarray(ndimage.maximum(hh, lab, np.arange(1, k + 1)))
        peaks = np.flatnonzero((size >= need) & (top - level >= cfg.split_prominence_m)) + 1
        if len(peaks) < 2:
            continue
        seeds = np.where(np.isin(lab, peaks), lab, 0)
        # A peak's seed keeps the colour pieces it covers a good share of: smoothed depth lifts a strip of the
        # lower neighbour above the level, which must not take that neighbour along.
        ccomp = _linked_components(m, links)
        seeds = _own_pieces(seeds, ccomp, cfg.seed_share)
        # Lower pixels join a seed level by level downwards (a coarse watershed of the height), along paths
        # of one colour: a lower object between two taller ones (a lying bottle) does not drain into them.
        for lower in np.arange(level, np.min(hh[m]) - cfg.split_step_m, -cfg.split_step_m):
            grow = m & (hh > lower) & (seeds == 0)
            if grow.any():
                comp = _linked_components(grow | (seeds > 0), links)
                seeds = _drain(seeds, grow, comp)
        # What no seed reached: its own object where it is object-sized, else the nearest seed's.
        rest = m & (seeds == 0)
        if rest.any():
            comp = _linked_components(rest, links)
            cid, cnt = np.unique(comp[rest], return_counts=True)
            nxt = int(seeds.max()) + 1
            # Its own object: object-sized, more than a thin band (an outline's depth bleed is one), and parted
            # from its neighbours by depth steps or concave creases; else it continues the neighbour it meets
            # smoothly the most (a label's print on its can).
            for c in cid[cnt >= need]:
                piece = comp == c
                zone = m & ~piece & ndimage.binary_dilation(piece, iterations=2 * cfg.band_px)
                if np.count_nonzero(ndimage.binary_erosion(piece, iterations=cfg.band_px)) >= need / 2 \
                        and rough[zone].mean() >= cfg.parted_fraction:
                    seeds[piece] = nxt
                    nxt += 1
                    continue
                smooth = np.bincount(seeds[zone & ~rough], minlength=nxt)[1:]
                if smooth.any():
                    seeds[piece] = int(np.argmax(smooth)) + 1
            rest = m & (seeds == 0)
            if rest.any():
                idx = ndimage.distance_transform_edt(seeds == 0, return_distances=False, return_indices=True)
                seeds[rest] = seeds[idx[0][rest], idx[1][rest]]
        return seeds
    return None


def _own_pieces(seeds: np.ndarray, ccomp: np.ndarray, share: float) -> np.ndarray:
    """Seeds (h, w) int (0 = none) kept only on the colour pieces ccomp (h, w) int (-1 none) of which they
    cover at least `share` (and each on its best-covered piece)."""
    held = (seeds > 0) & (ccomp >= 0)
    key, cnt = np.unique(np.stack([seeds[held], ccomp[held]], 1), axis=0, return_counts=True)
    size = np.bincount(ccomp[ccomp >= 0])
    frac = cnt / size[key[:, 1]]
    best = np.zeros(int(seeds.max()) + 1)
    np.maximum.at(best, key[:, 0], frac)
    keep = (frac >= share) | (frac >= best[key[:, 0]])
    ok = np.zeros((int(seeds.max()) + 1, int(ccomp.max()) + 1), bool)
    ok[key[keep, 0], key[keep, 1]] = True
    return np.where(held & ok[seeds, np.maximum(ccomp, 0)], seeds, 0)


def _drain(seeds: np.ndarray, grow: np.ndarray, comp: np.ndarray) -> np.ndarray:
    """Seeds (h, w) int (0 = none) grown over the pixels grow (h, w) bool: a component comp (h, w) int holding
    one seed's pixels gives that seed its grow pixels; one holding several gives each grow pixel its nearest
    seed's label; one holding none stays unseeded."""
    out = seeds.copy()
    held = (seeds > 0) & (comp >= 0)
    pairs = np.unique(np.stack([comp[held], seeds[held]], 1), axis=0)
    cid, nseed = np.unique(pairs[:, 0], return_counts=True)
    lut = np.zeros(int(comp.max()) + 2, np.int64)
    lut[pairs[:, 0] + 1] = pairs[:, 1]
    lut[cid[nseed > 1] + 1] = -1
    to = np.where(grow, lut[comp + 1], 0)
    out[to > 0] = to[to > 0]
    shared = to < 0
    if shared.any():
        idx = ndimage.distance_transform_edt(seeds == 0, return_distances=False, return_indices=True)
        out[shared] = seeds[idx[0][shared], idx[1][shared]]
    return out


def _finish(part: np.ndarray, world: np.ndarray, z: np.ndarray, over: np.ndarray, f: float,
            cfg: TabletopConfig, s: float) -> TabletopSegments:
    """Drop parts that are no objects (too small, flat, large, or off the table); ids 1..N by image column."""
    H, W = part.shape
    ids, inv = np.unique(part.ravel(), return_inverse=True)
    inv = inv.reshape(H, W)
    dropped = {"small": 0, "flat": 0, "large": 0, "off_table": 0, "out_of_view": 0}
    kept = []
    for k, pid in enumerate(ids):
        if pid < 0:
            continue
        m = inv == k
        zz = z[m]
        area = float(np.sum((zz / f) ** 2))
        if area < cfg.min_area_m2:
            dropped["small"] += 1
            continue
        pts = world[m]
        if np.percentile(pts[:, 2], 98) < cfg.min_object_height_m:
            dropped["flat"] += 1
            continue
        lo, hi = np.percentile(pts[:, :2], 2, axis=0), np.percentile(pts[:, :2], 98, axis=0)
        if np.linalg.norm(hi - lo) > cfg.max_extent_m:
            dropped["large"] += 1
            continue
        if over[m].mean() < cfg.min_inside_table:
            dropped["off_table"] += 1
            continue
        # Cut by the image frame over much of its outline: mostly out of view (a robot's gripper, a passer-by).
        outline = m & ~ndimage.binary_erosion(m)  # the frame counts as outside
        on_frame = np.count_nonzero(outline[0]) + np.count_nonzero(outline[-1]) + np.count_nonzero(outline[:, 0]) \
            + np.count_nonzero(outline[:, -1])
        if on_frame > cfg.max_frame_outline * np.count_nonzero(outline):
            dropped["out_of_view"] += 1
            continue
        kept.append(m)
    out = np.zeros((H, W), np.uint16)
    for i, m in enumerate(kept, start=1):
        out[m] = i
    return TabletopSegments(left_to_right(out), s, dropped)


def left_to_right(instance_mask: np.ndarray) -> np.ndarray:
    """Instance ids (H, W) renumbered 1..N (uint16) by the image column of each instance's centroid (then its
    row); 0 stays background."""
    ids = [int(i) for i in np.unique(instance_mask) if i != 0]
    vv, uu = np.indices(instance_mask.shape)
    flat = instance_mask.ravel()
    lut = np.zeros(int(flat.max()) + 1 if len(ids) else 1, np.uint16)
    cnt = np.bincount(flat, minlength=len(lut))
    cu = np.bincount(flat, uu.ravel(), len(lut)) / np.maximum(cnt, 1)
    cv = np.bincount(flat, vv.ravel(), len(lut)) / np.maximum(cnt, 1)
    for rank, i in enumerate(sorted(ids, key=lambda i: (cu[i], cv[i], i)), start=1):
        lut[i] = rank
    return lut[instance_mask]
