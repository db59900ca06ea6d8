"""Words for an unnamed object that a model can check in the image: its colour name (from its pixels), its size
class (from its cloud) and where it lies in the image ("on the left")."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

# Hue sectors [deg] of the colour names, as people name saturated colours (red wraps around 0).
_HUES = ((15, "red"), (40, "orange"), (70, "yellow"), (165, "green"), (255, "blue"), (290, "purple"),
         (335, "pink"), (360, "red"))
MIN_CHROMA = 15.0  # CIELAB chroma below which a colour is a grey, named by its value alone
SIZE_CLASSES_M = ((0.06, "small"), (0.15, "medium-sized"), (np.inf, "large"))  # largest extent below each bound


def cielab(rgb: np.ndarray) -> np.ndarray:
    """CIELAB (H, W, 3) float32 of an sRGB image (H, W, 3) uint8 (D65 white)."""
    c = rgb.astype(np.float32) / 255.0
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    M = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]], np.float32)
    xyz = lin @ M.T / np.array([0.95047, 1.0, 1.08883], np.float32)
    f = np.where(xyz > 216 / 24389, np.cbrt(xyz), (24389 / 27 * xyz + 16) / 116)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])], -1)


def colour_name(rgb_pixels: np.ndarray) -> str:
    """Name of the dominant colour of pixels (N, 3) uint8: the hue sector of their median (HSV) when it is
    coloured, else white / grey / black by value; dark orange is brown. Coloured: CIELAB chroma of at least
    MIN_CHROMA and, when dark (L* under 35), more chroma than lightness (a camera's colour cast tints a
    black object olive or blue, not as strongly as a dark colour is coloured)."""
    if len(rgb_pixels) == 0:
        return "dark"
    med = np.median(rgb_pixels.astype(float), axis=0)
    c = med / 255.0
    v, lo = float(c.max()), float(c.min())
    lightness, a_star, b_star = cielab(np.rint(med).astype(np.uint8)[None, None])[0, 0]
    chroma = float(np.hypot(a_star, b_star))
    if chroma < MIN_CHROMA or (lightness < 35 and chroma < lightness) or v < 0.15:
        return "white" if v > 0.75 else "grey" if v > 0.35 else "black"
    r, g, b = c
    if v == r:
        h = 60 * ((g - b) / (v - lo) % 6)
    elif v == g:
        h = 60 * ((b - r) / (v - lo) + 2)
    else:
        h = 60 * ((r - g) / (v - lo) + 4)
    name = next(n for bound, n in _HUES if h < bound)
    return "brown" if name in ("orange", "red") and v < 0.5 else name


def size_class(points_world: np.ndarray) -> str:
    """Size word of an object from its points (N, 3) [m]: its largest extent (2nd–98th percentile) against
    SIZE_CLASSES_M."""
    if len(points_world) < 2:
        return SIZE_CLASSES_M[0][1]
    ext = float(np.max(np.percentile(points_world, 98, axis=0) - np.percentile(points_world, 2, axis=0)))
    return next(n for bound, n in SIZE_CLASSES_M if ext < bound)


def image_side(mask: np.ndarray) -> str:
    """Where a mask (H, W) bool lies across the image: "on the left", "in the middle" or "on the right" (thirds
    of the width, by its centroid column)."""
    u = float(np.nonzero(mask)[1].mean()) / mask.shape[1]
    return "on the left" if u < 1 / 3 else "in the middle" if u < 2 / 3 else "on the right"


def describe_objects(rgb: np.ndarray, masks: list[np.ndarray], points_world: list[np.ndarray]) -> list[str]:
    """One noun phrase per object ("small red object"; "large white object on the left" where the plain phrase
    is shared): rgb (H, W, 3) uint8, masks [(H, W) bool], points_world [(N_i, 3) m]. Colours are read on each
    mask's core (eroded by 2 px where it keeps any pixel), away from the background at its border."""
    plain = []
    for m, p in zip(masks, points_world, strict=True):
        core = ndimage.binary_erosion(m, iterations=2)
        plain.append(f"{size_class(p)} {colour_name(rgb[core if core.any() else m])} object")
    out = []
    for i, phrase in enumerate(plain):
        shared = plain.count(phrase) > 1
        out.append(f"{phrase} {image_side(masks[i])}" if shared else phrase)
    return out
