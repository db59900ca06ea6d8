"""Depth-sensor models for the realistic world tests (no tests here): turn an exact rendered depth into what a real RGB-D camera returns.

Models range-dependent noise σ(z) = a·z² + b, quantisation, range limits, holes (blobs, and dark or
specular objects), flying pixels at silhouettes (mixed foreground/background returns) and a smooth,
low-frequency bias (ToF/stereo calibration residue). Depth is (H, W) float32 [m], 0 = invalid (SPEC).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import binary_dilation, gaussian_filter, maximum_filter, minimum_filter

from bopask.geometry import centred_K


@dataclass(frozen=True)
class DepthSensor:
    """A depth camera's resolution, field of view and error model (lengths in metres)."""

    name: str
    width: int
    height: int
    hfov_deg: float
    noise_quadratic: float = 0.001  # σ(z) = noise_quadratic · z² + noise_const_m
    noise_const_m: float = 0.0005
    quant_m: float = 0.001  # depth resolution (1 mm: a uint16 millimetre PNG)
    min_range_m: float = 0.2
    max_range_m: float = 3.0
    hole_fraction: float = 0.08  # of the valid pixels, lost in blobs (dark, specular, textureless patches)
    dark_fraction: float = 0.5  # of a dark object's pixels that return nothing
    flying_px: int = 1  # width of the band of mixed returns on each side of a silhouette [px]
    bias_rel: float = 0.0  # amplitude of the smooth bias as a fraction of depth

    def K(self) -> np.ndarray:
        """Intrinsics (3, 3): square pixels, principal point at the image centre."""
        return centred_K(0.5 * self.width / np.tan(np.radians(self.hfov_deg) / 2), self.width, self.height)


D435_VGA = DepthSensor("d435-640x480", 640, 480, 69.0)
D435_HD = DepthSensor("d435-1280x720", 1280, 720, 87.0, hole_fraction=0.12)
AZURE_KINECT = DepthSensor("azure-kinect-wfov", 640, 576, 100.0, noise_quadratic=0.0005, noise_const_m=0.001,
                           max_range_m=2.9, hole_fraction=0.06, flying_px=2, bias_rel=0.003)
ZED = DepthSensor("zed-hd", 1280, 720, 100.0, noise_quadratic=0.002, noise_const_m=0.0005, quant_m=0.0,
                  max_range_m=5.0, hole_fraction=0.05, flying_px=2, bias_rel=0.004)


def _smooth_field(shape: tuple[int, int], sigma_px: float, rng: np.random.Generator) -> np.ndarray:
    """A zero-mean, unit-std random field (H, W) smooth over sigma_px pixels (computed at 1/8 scale)."""
    h, w = max(2, shape[0] // 8), max(2, shape[1] // 8)
    f = gaussian_filter(rng.standard_normal((h, w)), sigma_px / 8, mode="reflect")
    f = (f - f.mean()) / max(f.std(), 1e-12)
    iy = np.minimum(np.arange(shape[0]) * h // shape[0], h - 1)
    ix = np.minimum(np.arange(shape[1]) * w // shape[1], w - 1)
    return f[np.ix_(iy, ix)]


def simulate_depth(depth_m: np.ndarray, instance_id: np.ndarray, sensor: DepthSensor, rng: np.random.Generator,
                   dark_ids: tuple[int, ...] = ()) -> np.ndarray:
    """The sensor's depth (H, W) float32 [m] of an exact depth (H, W) [m] (0 = nothing hit).

    instance_id (H, W) int: surface of each pixel (−1 = none); the ids in dark_ids lose dark_fraction
    of their pixels in blobs (black or shiny objects). Same rng state → same output.
    """
    d = depth_m.astype(np.float64)
    hit = d > 0
    shape = d.shape
    if sensor.bias_rel > 0:  # a radial bowl plus a tilt, as ToF/stereo calibration residue
        v, u = np.mgrid[0:shape[0], 0:shape[1]]
        x, y = (u - shape[1] / 2) / shape[1], (v - shape[0] / 2) / shape[0]
        a = rng.uniform(-1, 1, 3)
        d = d * (1 + sensor.bias_rel * (a[0] * (x * x + y * y) * 2 + a[1] * x + a[2] * y))
    # Mixed returns: within the band around a silhouette, a depth between the near and the far side.
    near = minimum_filter(np.where(hit, d, np.inf), size=3)
    far = maximum_filter(d, size=3)
    edge = hit & (far - near > np.maximum(0.03, 0.03 * d))
    if sensor.flying_px > 0 and np.any(edge):
        band = binary_dilation(edge, iterations=sensor.flying_px - 1) if sensor.flying_px > 1 else edge
        band &= hit
        k = 2 * sensor.flying_px + 1
        lo = minimum_filter(np.where(hit, d, np.inf), size=k)[band]
        hi = maximum_filter(d, size=k)[band]
        t = rng.uniform(0.0, 1.0, band.sum())
        d[band] = t * lo + (1 - t) * hi
    d = d + rng.standard_normal(shape) * (sensor.noise_quadratic * d * d + sensor.noise_const_m)
    if sensor.quant_m > 0:
        d = np.round(d / sensor.quant_m) * sensor.quant_m
    bad = ~hit | (d < sensor.min_range_m) | (d > sensor.max_range_m)
    if sensor.hole_fraction > 0:
        f = _smooth_field(shape, 6.0, rng)
        bad |= f > np.quantile(f[hit], 1 - sensor.hole_fraction)
    for i in dark_ids:
        on = instance_id == i
        if np.any(on):
            f = _smooth_field(shape, 3.0, rng)
            bad |= on & (f > np.quantile(f[on], 1 - sensor.dark_fraction))
    return np.where(bad, 0.0, d).astype(np.float32)
