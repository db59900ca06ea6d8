"""Image files: RGB (png/jpg, gray promoted to RGB), uint16 depth, masks. Errors name the file."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, UnidentifiedImageError

from bopask.errors import InputError

RGB_EXTS = (".png", ".jpg", ".jpeg", ".tif", ".tiff")


def read_json(path: Path) -> Any:
    """Parse a JSON file; missing or corrupt files raise InputError naming the file."""
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except json.JSONDecodeError as e:
        raise InputError(f"corrupt JSON (line {e.lineno}, column {e.colno}: {e.msg})", path) from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"unreadable: {e}", path) from None


def _open(path: Path) -> Image.Image:
    try:
        im = Image.open(path)
        im.load()
        return im
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as e:
        raise InputError(f"unreadable image ({e.__class__.__name__})", path) from None


def read_rgb(path: Path) -> np.ndarray:
    """RGB image (H, W, 3) uint8; gray and palette images are converted."""
    im = _open(path)
    if im.mode != "RGB":
        im = im.convert("RGB")
    return np.asarray(im)


def image_size(path: Path) -> tuple[int, int]:
    """(W, H) of an image file without decoding its pixels."""
    try:
        with Image.open(path) as im:
            return im.size
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except (UnidentifiedImageError, OSError) as e:
        raise InputError(f"unreadable image ({e.__class__.__name__})", path) from None


def read_depth_png(path: Path, depth_scale: float) -> np.ndarray:
    """Depth (H, W) float32 [m] from a 16-bit PNG in units of `depth_scale` millimetres; 0 = invalid."""
    im = _open(path)
    arr = np.asarray(im)
    if arr.ndim != 2:
        raise InputError(f"depth must be a single-channel image, got shape {arr.shape}", path)
    return (arr.astype(np.float32) * np.float32(depth_scale * 1e-3)).astype(np.float32)


def read_depth_npy(path: Path) -> np.ndarray:
    """Depth (H, W) float32 [m] from a .npy file; NaN/inf/0 are invalid."""
    try:
        arr = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except (ValueError, OSError) as e:
        raise InputError(f"unreadable .npy ({e})", path) from None
    if arr.ndim != 2 or not np.issubdtype(arr.dtype, np.number):
        raise InputError(f"depth must be a numeric H×W array, got {arr.dtype} {arr.shape}", path)
    return arr.astype(np.float32)


def read_mask(path: Path) -> np.ndarray:
    """Mask image (H, W) with its integer values (uint8/uint16 instance ids or 0/255)."""
    arr = np.asarray(_open(path))
    if arr.ndim == 3:
        arr = arr[..., 0]
    return arr


def write_png(path: Path, arr: np.ndarray) -> None:
    """Write uint8 (H, W[, 3]) or uint16 (H, W) as PNG, deterministically (no metadata)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    # Pillow infers "I;16" for uint16 (and rejects an explicit mode= since 11.3).
    im = Image.fromarray(np.ascontiguousarray(arr))
    im.save(path, format="PNG", optimize=False, compress_level=6)
