"""Where the fingers really touch: close the pads along x over the object's points, per grasp frame.

The two pads sweep the slab |y| ≤ finger_width/2, −finger_length ≤ z ≤ 0 of the grasp frame (tips at
z = 0). Object points inside the slab and between the open fingers are what the pads meet first: the
extreme ones along x are the contacts. Points where a finger itself would be (after centring the hand
on the contacts), or inside the palm or corridor, make the grasp collide with its own object.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bopask.grasp.gripper import Gripper

CHUNK = 64  # grasps per pass: the (CHUNK, 3, N) coordinates and their masks stay in L2 for N ≈ 2000
PATCH_M = 0.002  # the contact patch: points under a pad within this of its first touch along x ...
PATCH_RADIUS_M = 0.01  # ... and within this of the first-touch point (one surface, not a distant one)
LINE_COS = np.cos(np.deg2rad(10.0))  # contact samples whose line turns further from x move onto one line along x
PROBE_CHUNK = 1024  # grasps per pass of the reach probe: (1024, 3, 256) coordinates
FAR_M = np.float32(1e30)  # masked-out coordinates move this far: as good as ±inf, and ~6× faster than np.where


@dataclass(frozen=True)
class Closure:
    """Result of closing the fingers for G grasps (frame of the input points)."""

    T_frame_from_grasp: np.ndarray  # (G, 4, 4), re-centred between the real contacts along x
    width_m: np.ndarray  # (G,) distance between the contacts along x
    contacts: np.ndarray  # (G, 2, 3) [m] left (−x), right (+x)
    normals: np.ndarray  # (G, 2, 3) unit outward normals at the contacts (patch means)
    cone_cos: np.ndarray  # (G,) worst cosine between an inward contact normal (own or patch mean) and the contact line
    ok: np.ndarray  # (G,) bool: both pads touch and no part of the gripper is inside the object


@dataclass(frozen=True)
class _Patch:
    """One pad's contact patch over g grasps, as sparse (row, point) entries sorted by row then point."""

    rows: np.ndarray  # (k,) grasp row of each entry
    cols: np.ndarray  # (k,) point index of each entry
    starts: np.ndarray  # (g,) first entry of each row (every row has one: its first-touch point)


def to_grasp_frames(T_frame_from_grasp: np.ndarray, points32: np.ndarray) -> np.ndarray:
    """Coordinates (G, 3, N) float32 of points (N, 3) float32 [m] in each of G grasp frames (G, 4, 4):
    x, y, z rows, each contiguous (millimetre-exact here)."""
    R = T_frame_from_grasp[:, :3, :3].astype(np.float32)
    t = np.einsum("gi,gij->gj", T_frame_from_grasp[:, :3, 3], T_frame_from_grasp[:, :3, :3]).astype(np.float32)
    # One (3G, 3) @ (3, N) product: 3× faster than G small ones, bit-identical (the same 3-term dot products).
    local = (R.transpose(0, 2, 1).reshape(-1, 3) @ points32.T).reshape(len(R), 3, len(points32))
    local -= t[:, :, None]
    return local


def _unmasked(v: np.ndarray) -> np.ndarray:
    """Row minima v (g,) float32 of values pushed FAR_M away outside a mask: +inf where the mask was empty."""
    return np.where(v >= FAR_M / 2, np.float32(np.inf), v)


def _patch(near: np.ndarray, local: np.ndarray, first: np.ndarray) -> _Patch:
    """The points of near (g, N) bool (within PATCH_M of the first touch along x) that also lie within
    PATCH_RADIUS_M of the first-touch points first (g,) of local (g, 3, N) [m]."""
    r, c = np.divmod(np.flatnonzero(near), near.shape[1])  # np.nonzero's entries, several times faster
    d = local[r, :, c] - local[r, :, first[r]]
    keep = np.linalg.norm(d, axis=1) <= PATCH_RADIUS_M
    r, c = r[keep], c[keep]
    return _Patch(r, c, np.searchsorted(r, np.arange(len(near))))


def _row_sums(p: _Patch, values: np.ndarray, buf: np.ndarray) -> np.ndarray:
    """Sums (g,) over each row's patch entries of values (g, N) float32, summed densely as numpy sums a
    masked product (same rounding); buf (≥ g, N) float32 is all zero and is left so."""
    b = buf[:len(p.starts)]
    b[p.rows, p.cols] = values[p.rows, p.cols]
    out = b.sum(1)
    b[p.rows, p.cols] = 0
    return out


def _centroid(p: _Patch, ly: np.ndarray, lz: np.ndarray, buf: np.ndarray) -> np.ndarray:
    """Centroid (g, 2) in the pad plane (y, z) of each grasp's patch points (ly, lz (g, N) [m])."""
    cnt = np.maximum(np.bincount(p.rows, minlength=len(p.starts)), 1)
    return np.stack([_row_sums(p, ly, buf) / cnt, _row_sums(p, lz, buf) / cnt], 1)


def _nearest(p: _Patch, ly: np.ndarray, lz: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Index (g,) of the patch point nearest the point c (g, 2) of the pad plane (y, z) (the first on ties)."""
    d2 = (ly[p.rows, p.cols] - c[p.rows, 0]) ** 2 + (lz[p.rows, p.cols] - c[p.rows, 1]) ** 2
    hit = np.flatnonzero(d2 == np.minimum.reduceat(d2, p.starts)[p.rows])
    first = hit[np.r_[True, p.rows[hit[1:]] != p.rows[hit[:-1]]]]
    return p.cols[first]


def _normal_sums(p: _Patch, normals: np.ndarray) -> np.ndarray:
    """Sums (g, k) over each row's patch entries of per-point normals (N, k) (k = 3, or 6: two sets)."""
    return np.add.reduceat(normals[p.cols], p.starts)


def _unit(v: np.ndarray) -> np.ndarray:
    """Rows of v (g, 3) scaled to unit length (zero rows stay zero)."""
    return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-12)


def _self_collision(lx: np.ndarray, ay: np.ndarray, lz: np.ndarray, slab: np.ndarray, half_open: np.ndarray,
                    g: Gripper) -> np.ndarray:
    """(g,) bool: some point (x, |y|, z (g, N) [m] in re-centred grasp frames; slab: |y| and z within the
    pads' sweep) is inside a finger, the palm or the corridor."""
    L, P, C = g.finger_length_m, g.palm_depth_m, g.corridor_length_m
    ax = np.abs(lx)
    finger = slab & (ax >= half_open[:, None]) & (ax <= half_open[:, None] + g.finger_thickness_m)
    palm = (ax <= g.palm_width_m / 2) & (ay <= g.palm_thickness_m / 2) & (lz < -L) & (lz >= -L - P)
    corridor = (ax <= g.corridor_width_m / 2) & (ay <= g.corridor_width_m / 2) & (lz < -L - P) & (lz >= -L - P - C)
    return (finger | palm | corridor).any(1)


def _behind(ax: np.ndarray, ay: np.ndarray, g: Gripper) -> np.ndarray:
    """(g, N) bool: points (|x|, |y| (g, N) [m] in grasp frames) in the palm's or the corridor's footprint."""
    return ((ax <= g.palm_width_m / 2) & (ay <= g.palm_thickness_m / 2)) | (
        (ax <= g.corridor_width_m / 2) & (ay <= g.corridor_width_m / 2))


def _may_reach(T_frame_from_grasp: np.ndarray, points32: np.ndarray, gripper: Gripper, min_depth_m: float,
               n_probe: int = 256) -> np.ndarray:
    """(G,) bool: False where even a subset of the points (N, 3) float32 stops the palm short of
    min_depth_m (safe to drop: more points can only stop it sooner)."""
    probe = points32[np.linspace(0, len(points32) - 1, min(n_probe, len(points32))).astype(np.int64)]
    out = np.zeros(len(T_frame_from_grasp), bool)
    for s in range(0, len(out), PROBE_CHUNK):
        local = to_grasp_frames(T_frame_from_grasp[s:s + PROBE_CHUNK], probe)
        behind = _behind(np.abs(local[:, 0]), np.abs(local[:, 1]), gripper)
        z_near = _unmasked((local[:, 2] + FAR_M * ~behind).min(1))
        out[s:s + PROBE_CHUNK] = gripper.finger_length_m + z_near - 1e-3 >= min_depth_m
    return out


def close_fingers(T_frame_from_grasp: np.ndarray, opening_m: np.ndarray, points: np.ndarray,
                  normals: np.ndarray, gripper: Gripper, min_depth_m: float, max_depth_m: float | np.ndarray,
                  check_normals: np.ndarray | None = None, edge_points: np.ndarray | None = None) -> Closure:
    """Close the fingers of G grasps over one object's points (N, 3) and unit normals (N, 3) [m].

    check_normals: optional (N, 3) second estimate of the normals (e.g. over a smaller radius) that the
    contact points and their patches must also pass in the friction-cone cosine (edges disagree);
    edge_points: optional (N,) bool, points where a contact fails the cone test outright.

    T_frame_from_grasp (G, 4, 4) has its origin at the sampled contacts' midpoint; opening_m (G,).
    Each hand moves in along z as deep as the palm allows (the fingertips end up to max_depth_m beyond
    that midpoint; max_depth_m: one for all, or (G,) one per grasp) and is rejected when it cannot reach
    min_depth_m.
    """
    G = len(T_frame_from_grasp)
    points32 = points.astype(np.float32)
    reach = _may_reach(T_frame_from_grasp, points32, gripper, min_depth_m)
    T_out = T_frame_from_grasp.copy()
    width = np.zeros(G)
    con = np.zeros((G, 2, 3))
    nor = np.zeros((G, 2, 3))
    ok = np.zeros(G, bool)
    cos = np.full(G, -1.0)
    g = gripper
    L, hw = g.finger_length_m, g.finger_width_m / 2
    both_normals = normals if check_normals is None else np.concatenate([normals, check_normals], 1)
    # Scratch (CHUNK, N) zeros for the patch sums: dense sums round exactly as a masked product does.
    buf = np.zeros((CHUNK, len(points)), np.float32)
    todo = np.flatnonzero(reach)
    for s in range(0, len(todo), CHUNK):
        sl = todo[s:s + CHUNK]
        T = T_frame_from_grasp[sl]
        rows = np.arange(len(T))
        half = (opening_m[sl] / 2).astype(np.float32)
        local = to_grasp_frames(T, points32)
        lx, ly, lz = local[:, 0], local[:, 1], local[:, 2]
        ax, ay = np.abs(lx), np.abs(ly)
        # Deepest approach: the palm and corridor stop at the object's nearest point in their footprint.
        z_near = _unmasked((lz + FAR_M * ~_behind(ax, ay, g)).min(1))
        cap = max_depth_m if np.isscalar(max_depth_m) else np.asarray(max_depth_m, np.float32)[sl]
        depth = np.minimum(cap, L + z_near - 1e-3).astype(np.float32)
        lz = lz - depth[:, None]
        slab = (ay <= hw) & (lz >= -L) & (lz <= 0)
        between = slab & (ax < half[:, None])
        far = FAR_M * ~between
        x_in_lo, x_in_hi = lx + far, lx - far
        i_first_lo, i_first_hi = np.argmin(x_in_lo, 1), np.argmax(x_in_hi, 1)
        x_lo = _unmasked(x_in_lo[rows, i_first_lo])
        x_hi = -_unmasked(-x_in_hi[rows, i_first_hi])
        touch = (depth >= min_depth_m) & np.isfinite(x_lo) & np.isfinite(x_hi) & (x_hi - x_lo >= g.min_width_m)
        # Each pad's contact patch: what lies within PATCH_M of its first touch (a pad meeting a face at a
        # slight tilt complies onto it); the squeezing force acts along the line along x midway between
        # the two patches' centres, and the patch points nearest it carry the contacts' normals.
        patch_lo = _patch(x_in_lo <= x_lo[:, None] + PATCH_M, local, i_first_lo)
        patch_hi = _patch(x_in_hi >= x_hi[:, None] - PATCH_M, local, i_first_hi)
        mid = (_centroid(patch_lo, ly, lz, buf) + _centroid(patch_hi, ly, lz, buf)) / 2
        i_lo, i_hi = _nearest(patch_lo, ly, lz, mid), _nearest(patch_hi, ly, lz, mid)
        sum_lo, sum_hi = _normal_sums(patch_lo, both_normals), _normal_sums(patch_hi, both_normals)
        n_lo, n_hi = _unit(sum_lo[:, :3]), _unit(sum_hi[:, :3])
        # Flat pads squeeze along x: where the two nearest samples lie off one line along x (across a thin
        # wall, a sample spacing turns their line far off the normals) the contacts move onto the line
        # midway, where it meets each nearest sample's tangent plane.
        c_pts = np.stack([points[i_lo], points[i_hi]], 1)
        d = _unit(c_pts[:, 1] - c_pts[:, 0])
        oblique = np.einsum("gi,gi->g", d, T[:, :3, 0]) < LINE_COS
        supported = np.ones(len(T), bool)  # the tangent plane meets the line within PATCH_M of its sample
        for side, i_side, n_side in ((0, i_lo, n_lo), (1, i_hi, n_hi)):
            n_loc = np.einsum("gji,gj->gi", T[:, :3, :3], n_side)  # the patch normal in the grasp frame
            off_y, off_z = mid[:, 0] - ly[rows, i_side], mid[:, 1] - lz[rows, i_side]
            nx = np.where(n_loc[:, 0] < 0, -1, 1) * np.maximum(np.abs(n_loc[:, 0]), 0.5)
            dx = (n_loc[:, 1] * off_y + n_loc[:, 2] * off_z) / nx
            supported &= np.abs(dx) <= PATCH_M / 2
            c_local = np.stack([lx[rows, i_side] - dx, mid[:, 0], mid[:, 1] + depth], 1).astype(float)
            on_line = T[:, :3, 3] + np.einsum("gij,gj->gi", T[:, :3, :3], c_local)
            c_pts[:, side] = np.where(oblique[:, None], on_line, c_pts[:, side])
        con[sl] = c_pts
        nor[sl, 0], nor[sl, 1] = n_lo, n_hi
        width[sl] = np.where(touch, x_hi - x_lo, 0)
        d = np.where(oblique[:, None], T[:, :3, 0], d)
        # Inward normal −n must point along +d̂ at the left contact and along −d̂ at the right one; both the
        # contact point's own normal and its patch's mean must pass.
        cos_lo = np.minimum(-np.einsum("gi,gi->g", normals[i_lo], d), -np.einsum("gi,gi->g", n_lo, d))
        cos_hi = np.minimum(np.einsum("gi,gi->g", normals[i_hi], d), np.einsum("gi,gi->g", n_hi, d))
        if check_normals is not None:
            f_lo, f_hi = _unit(sum_lo[:, 3:]), _unit(sum_hi[:, 3:])
            cos_lo = np.minimum(cos_lo, np.minimum(-np.einsum("gi,gi->g", check_normals[i_lo], d),
                                                   -np.einsum("gi,gi->g", f_lo, d)))
            cos_hi = np.minimum(cos_hi, np.minimum(np.einsum("gi,gi->g", check_normals[i_hi], d),
                                                   np.einsum("gi,gi->g", f_hi, d)))
        cos[sl] = np.minimum(cos_lo, cos_hi)
        if edge_points is not None:
            cos[sl] = np.where(edge_points[i_lo] | edge_points[i_hi], -1.0, cos[sl])
        shift = np.where(touch, (np.where(touch, x_lo, 0) + np.where(touch, x_hi, 0)) / 2, 0).astype(np.float32)
        T_out[sl, :3, 3] += shift[:, None] * T[:, :3, 0] + np.where(touch, depth, 0)[:, None] * T[:, :3, 2]
        # Only grasps that pass everything else need the dense self-collision test.
        live = np.flatnonzero(touch & (supported | ~oblique))
        ok[sl[live]] = ~_self_collision(lx[live] - shift[live, None], ay[live], lz[live], slab[live], half[live], g)
    return Closure(T_out, width, con, nor, np.where(ok, cos, -1.0), ok)
