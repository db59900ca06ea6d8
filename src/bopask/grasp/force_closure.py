"""Two-finger force closure with Coulomb friction (Nguyen 1988): the line joining the contacts must lie
inside both friction cones, i.e. make at most atan(μ) with each inward normal."""

from __future__ import annotations

import numpy as np


def cone_margin(cos_worst: np.ndarray, mu: float) -> np.ndarray:
    """Margin (G,) 1 − angle / atan(μ) of the worst cosines (G,) between inward normals and the contact line."""
    return 1 - np.arccos(np.clip(cos_worst, -1, 1)) / np.arctan(mu)
