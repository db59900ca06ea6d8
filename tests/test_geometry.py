"""geometry.py against independent definitions."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from bopask.geometry import is_rotation


def test_is_rotation_agrees_with_its_singular_value_definition() -> None:
    """The SVD-free fast path accepts exactly what 'singular values within tol of 1, det > 0' accepts."""
    rng = np.random.default_rng(0)
    n_accepted = 0
    for k in range(3000):
        R = Rotation.random(random_state=k).as_matrix() + rng.normal(scale=rng.choice([1e-4, 1e-2, 3e-2, 0.1]),
                                                                    size=(3, 3))
        if k % 7 == 0:
            R = -R  # reflections
        tol = float(rng.choice([1e-3, 0.05]))
        sv = np.linalg.svd(R, compute_uv=False)
        expected = bool(np.all(np.abs(sv - 1) <= tol) and np.linalg.det(R) > 0)
        assert is_rotation(R, tol) == expected
        n_accepted += expected
    assert 300 < n_accepted < 2700  # both outcomes well represented
