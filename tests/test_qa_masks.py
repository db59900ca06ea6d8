"""The rearrangement marker: the mask pixel farthest from its border, equal to a whole-image distance
transform (the cropped computation must not change a single point)."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import distance_transform_edt

from bopask.qa.masks import interior_point


def test_interior_point_equals_the_whole_image_transform() -> None:
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(300):
        H, W = rng.integers(5, 60, 2)
        m = np.zeros((H, W), bool)
        for _ in range(rng.integers(1, 4)):
            a, b = np.sort(rng.integers(0, H, 2))
            c, d = np.sort(rng.integers(0, W, 2))
            m[a:b + 1, c:d + 1] = True
        m &= rng.random((H, W)) > 0.1
        if not m.any():
            continue
        full = distance_transform_edt(np.pad(m, 1))[1:-1, 1:-1]
        v, u = np.unravel_index(int(np.argmax(full)), full.shape)
        assert interior_point(m) == [float(u), float(v)]
        assert m[v, u]
        checked += 1
    assert checked > 250
