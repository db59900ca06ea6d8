"""Spatial relations of object pairs from their 3D boxes in a z-up world, as seen by one camera.

left/right: along the camera's right axis laid flat on the table (and the image columns must agree);
in front/behind: along the camera's viewing direction laid flat on the table (in front = nearer the
camera); above/below: by world z (a is above b when a's bottom is at or over b's top). Each relation is
tri-state: 1 true, 0 false, -1 ambiguous (within the margin), and ambiguous pairs are not asked.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bopask.geometry import transform_points


@dataclass(frozen=True)
class RelationConfig:
    """Margins under which a relation is ambiguous and not asked."""

    lateral_margin_m: float = 0.03  # left/right and front/behind: centre offset along the axis [m]
    image_margin_px: float = 8.0  # left/right: the projected centres must differ by this much too [px]
    vertical_tol_m: float = 0.01  # above: a's bottom may sink this far into b's top [m]
    depth_margin_m: float = 0.04  # farther/closer: difference of distances to the camera [m]
    min_visib_fract: float = 0.3  # objects less visible than this are not asked about


def table_axes(T_world_from_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Camera right and forward directions (3,) each, projected onto the world xy plane and normalised.

    A camera looking straight down has a forward axis with no horizontal part: its image-up
    direction (−y) is used instead, which is what "behind" means on a top-down image.
    """
    R = T_world_from_cam[:3, :3]
    right = R[:, 0] * [1.0, 1.0, 0.0]
    fwd = R[:, 2] * [1.0, 1.0, 0.0]
    if np.linalg.norm(fwd) < 1e-3:
        fwd = -R[:, 1] * [1.0, 1.0, 0.0]
    return right / np.linalg.norm(right), fwd / np.linalg.norm(fwd)


def tristate(true: np.ndarray, false: np.ndarray) -> np.ndarray:
    """(N, N) int8: 1 where `true`, 0 where `false`, −1 elsewhere and on the diagonal."""
    out = np.full(true.shape, -1, dtype=np.int8)
    out[false] = 0
    out[true] = 1
    np.fill_diagonal(out, -1)
    return out


def spatial_matrix(lo_world: np.ndarray, hi_world: np.ndarray, T_world_from_cam: np.ndarray, K: np.ndarray,
                   cfg: RelationConfig) -> dict[str, np.ndarray]:
    """Tri-state relation matrices, one (N, N) int8 per relation: M[i, j] = relation(object i, object j).

    lo_world, hi_world: (N, 3) [m] world AABBs of the N objects; T_world_from_cam (4, 4); K (3, 3).
    """
    lo, hi = np.asarray(lo_world, float), np.asarray(hi_world, float)
    c = (lo + hi) / 2
    right, fwd = table_axes(T_world_from_cam)
    s = c @ right
    f = c @ fwd
    T_cam_from_world = np.linalg.inv(T_world_from_cam)
    c_cam = transform_points(T_cam_from_world, c)
    u = K[0, 0] * c_cam[:, 0] / c_cam[:, 2] + K[0, 2]
    ds = s[None, :] - s[:, None]  # [i, j] = s_j − s_i: positive when i is left of j
    du = u[None, :] - u[:, None]
    m, mp = cfg.lateral_margin_m, cfg.image_margin_px
    left = tristate((ds > m) & (du > mp), (ds < -m) & (du < -mp))
    df = f[None, :] - f[:, None]  # positive when i is nearer the camera than j
    front = tristate(df > m, df < -m)
    above_t = lo[:, None, 2] >= hi[None, :, 2] - cfg.vertical_tol_m
    above_f = lo[:, None, 2] <= lo[None, :, 2] + cfg.vertical_tol_m
    above = tristate(above_t, above_f & ~above_t)
    return {"left_of": left, "right_of": left.T.copy(), "in_front_of": front, "behind": front.T.copy(),
            "above": above, "below": above.T.copy()}
