"""Two-finger force closure with Coulomb friction (Nguyen 1988): the line joining the contacts must lie
inside both friction cones, i.e. make at most atan(μ) with each inward normal."""

from __future__ import annotations

import numpy as np


def friction_cone_margin(contacts: np.ndarray, normals: np.ndarray, mu: float) -> np.ndarray:
    """Margin (G,) in (−∞, 1]: 1 − (larger cone angle) / atan(μ); the grasp is force-closure iff ≥ 0.

    contacts: (G, 2, 3) [m] left, right; normals: (G, 2, 3) unit outward normals there.
    """
    d = contacts[:, 1] - contacts[:, 0]
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    cos_l = np.einsum("gi,gi->g", -normals[:, 0], d)  # inward normal at left vs. line towards right
    cos_r = np.einsum("gi,gi->g", normals[:, 1], d)  # inward normal at right (−n) vs. line towards left (−d)
    return cone_margin(np.minimum(cos_l, cos_r), mu)


def cone_margin(cos_worst: np.ndarray, mu: float) -> np.ndarray:
    """Margin (G,) 1 − angle / atan(μ) of the worst cosines (G,) between inward normals and the contact line."""
    return 1 - np.arccos(np.clip(cos_worst, -1, 1)) / np.arctan(mu)
