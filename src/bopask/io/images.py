"""Image files: RGB (png/jpg, gray promoted to RGB), uint16 depth, masks. Errors name the file."""

from __future__ import annotations

import io
import json
import re
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, UnidentifiedImageError

from bopask.errors import InputError

RGB_EXTS = (".png", ".jpg", ".jpeg", ".tif", ".tiff")


class _DuplicateKey(ValueError):
    pass


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict:
    """object_pairs_hook: a JSON object as a dict, refusing a key given twice (json keeps the last silently)."""
    d = dict(pairs)
    if len(d) != len(pairs):
        seen: set[str] = set()
        raise _DuplicateKey(next(k for k, _ in pairs if k in seen or seen.add(k)))  # type: ignore[func-returns-value]
    return d


def read_json(path: Path) -> Any:
    """Parse a JSON file (a leading UTF-8 BOM is allowed); missing, corrupt or ambiguous (a key twice in one
    object) files raise InputError naming the file."""
    try:
        with open(path, encoding="utf-8-sig") as f:
            return json.load(f, object_pairs_hook=_unique_keys)
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except json.JSONDecodeError as e:
        raise InputError(f"corrupt JSON (line {e.lineno}, column {e.colno}: {e.msg})", path) from None
    except _DuplicateKey as e:
        raise InputError(f"corrupt JSON: key {e.args[0]!r} appears twice in one object", path) from None
    except RecursionError:
        raise InputError("corrupt JSON: nested too deeply", path) from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"unreadable: {e}", path) from None


def json_numbers(raw: object, n: int) -> np.ndarray:
    """`n` JSON numbers (a flat or nested list, row-major) as float64 (n,); ValueError when any leaf is not an
    int or float (strings, booleans and null are not numbers) or the count differs."""
    if isinstance(raw, list) and len(raw) == n and all(type(x) is float or type(x) is int for x in raw):
        return np.array(raw, float)  # the common flat case (bool is not int here: type(True) is bool)

    def leaves(x: object) -> list[float]:
        if isinstance(x, list | tuple):
            return [v for e in x for v in leaves(e)]
        if isinstance(x, int | float) and not isinstance(x, bool):
            return [float(x)]
        raise ValueError(f"{x!r} is not a number")

    out = leaves(raw)
    if len(out) != n:
        raise ValueError(f"{len(out)} numbers, expected {n}")
    return np.array(out, float)


def positive_number(raw: object, key: str, path: Path) -> float:
    """`raw` (a JSON number: not a string or boolean) as a finite positive float; InputError naming `key` and
    `path` otherwise."""
    if isinstance(raw, bool) or not isinstance(raw, int | float):
        raise InputError(f"{key} must be a number, got {raw!r}", path)
    v = float(raw)
    if not np.isfinite(v) or v <= 0:
        raise InputError(f"{key} must be positive, got {v}", path)
    return v


_INT_KEY = re.compile(r"0|[1-9][0-9]*")


def int_key(key: str, what: str, path: Path | str) -> int:
    """A JSON object key such as "12" as an int; InputError "<what> '<key>' is not an integer" naming `path`
    unless it is written plainly (no sign, padding, spaces or decimals), as lookups by str(id) need."""
    if not _INT_KEY.fullmatch(key):
        raise InputError(f"{what} {key!r} is not an integer (plain digits, no sign or padding)", path)
    return int(key)


def parse_K(raw: object, path: Path, what: str = "") -> np.ndarray:
    """Intrinsics (3, 3) [px] from BOP's row-major cam_K; InputError naming `path` (and `what`, e.g. the
    frame) when it is not 9 finite numbers with positive focal lengths and an invertible matrix."""
    pre = f"{what}: " if what else ""
    try:
        K = json_numbers(raw, 9).reshape(3, 3)
    except ValueError:
        raise InputError(f"{pre}cam_K must hold 9 numbers", path) from None
    if not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0 or abs(np.linalg.det(K)) < 1e-9:
        raise InputError(f"{pre}cam_K is zero or singular (fx={K[0, 0]}, fy={K[1, 1]})", path)
    return K


@contextmanager
def _image_errors(path: Path) -> Iterator[None]:
    """Turn a missing, unidentifiable or truncated image file into InputError naming it."""
    try:
        yield
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except Image.DecompressionBombError:
        raise InputError("image too large to decode (Pillow's decompression-bomb limit)", path) from None
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as e:
        raise InputError(f"unreadable image ({e.__class__.__name__})", path) from None


# Pillow modes of 16/32-bit (gray) images: read_rgb scales them to 8 bits, and OUT holds 8-bit copies.
HIGH_BIT_MODES = ("I", "I;16", "I;16B", "I;16L", "I;16N", "F")
# Pillow modes of 8-bit images: a depth PNG in one is not BOP's 16-bit depth.
LOW_BIT_MODES = ("1", "L", "P", "LA", "PA")


def check_rgb_mode(mode: str, path: Path) -> None:
    """InputError naming `path` when an image of Pillow mode `mode` is not 8 bits per channel (where only
    8-bit images belong: a dataset's own OUT/images)."""
    if mode in HIGH_BIT_MODES:
        raise InputError(f"rgb image is {mode} (16/32-bit): expected 8 bits per channel", path)


def _open(path: Path) -> Image.Image:
    with _image_errors(path):
        im = Image.open(path)
        im.load()
        return im


def verify_image(path: Path, size: tuple[int, int] | None = None) -> None:
    """Check that an image file is whole (and of `size` (W, H) if given) without keeping its pixels.

    PNGs are checked chunk by chunk (CRCs to the end), far cheaper than decoding; other formats decode.
    """
    with _image_errors(path), Image.open(path) as im:
        if size is not None and im.size != tuple(size):
            raise InputError(f"image is {im.size[0]}x{im.size[1]}, expected {size[0]}x{size[1]}", path)
        if im.format == "PNG":
            im.verify()
        else:
            im.load()


def to_uint8(gray: np.ndarray) -> np.ndarray:
    """A 16/32-bit gray image (H, W) as uint8, scaled so that its brightest pixel is 255: industrial cameras
    fill anything from 10 to 16 of the bits, so a fixed shift would leave some images nearly black."""
    a = np.nan_to_num(gray.astype(np.float64), nan=0.0, posinf=0.0, neginf=0.0).clip(min=0.0)
    peak = float(a.max(initial=0.0))
    return np.zeros(a.shape, np.uint8) if peak <= 0 else np.round(a * (255.0 / peak)).astype(np.uint8)


def read_rgb(path: Path) -> np.ndarray:
    """RGB image (H, W, 3) uint8; gray and palette images are converted, 16/32-bit gray ones scaled
    (`to_uint8`)."""
    im = _open(path)
    if im.mode in HIGH_BIT_MODES:
        return np.repeat(to_uint8(np.asarray(im))[..., None], 3, axis=2)
    if im.mode != "RGB":
        im = im.convert("RGB")
    return np.asarray(im)


def png_bytes(arr: np.ndarray) -> bytes:
    """`write_png`'s bytes for uint8 (H, W[, 3]) or uint16 (H, W), deterministically (no metadata)."""
    buf = io.BytesIO()
    # Pillow infers "I;16" for uint16 (and rejects an explicit mode= since 11.3).
    Image.fromarray(np.ascontiguousarray(arr)).save(buf, format="PNG", optimize=False, compress_level=6)
    return buf.getvalue()


def image_header(path: Path) -> tuple[tuple[int, int], str]:
    """(W, H) and Pillow mode of an image file without decoding its pixels."""
    with _image_errors(path), Image.open(path) as im:
        return im.size, im.mode


def read_depth_png(path: Path, depth_scale: float) -> np.ndarray:
    """Depth (H, W) float32 [m] from a 16-bit PNG in units of `depth_scale` millimetres; 0 = invalid."""
    im = _open(path)
    if im.mode in LOW_BIT_MODES:
        raise InputError(f"depth must be a 16-bit PNG, got an 8-bit one (mode {im.mode})", path)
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
    except EOFError:
        raise InputError("empty or truncated .npy", path) from None
    except (ValueError, OSError) as e:
        raise InputError(f"unreadable .npy ({e})", path) from None
    if arr.ndim != 2 or not (np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)):
        raise InputError(f"depth must be a numeric H×W array, got {arr.dtype} {arr.shape}", path)
    return arr.astype(np.float32)


# Plausible median of valid depth [m]: beyond these the file is in the wrong units (m vs mm) or scale.
MIN_MEDIAN_DEPTH_M = 0.02
MAX_MEDIAN_DEPTH_M = 50.0


def valid_depth_m(depth_m: np.ndarray, path: Path) -> np.ndarray:
    """Depth (H, W) float32 [m] with NaN/inf/negative set to 0 (invalid); InputError naming `path` when no
    pixel is valid or the median valid depth lies outside [MIN_MEDIAN_DEPTH_M, MAX_MEDIAN_DEPTH_M]."""
    d = np.where(np.isfinite(depth_m) & (depth_m > 0), depth_m, 0).astype(np.float32)
    valid = d[d > 0]
    if valid.size == 0:
        raise InputError("depth has no valid pixel (all 0, NaN or inf)", path)
    med = float(np.median(valid))
    if not MIN_MEDIAN_DEPTH_M <= med <= MAX_MEDIAN_DEPTH_M:
        raise InputError(f"depth median is {med:.4g} m, outside {MIN_MEDIAN_DEPTH_M}-{MAX_MEDIAN_DEPTH_M:g} m: "
                         "wrong depth_scale or units (PNG: millimetres x depth_scale; .npy: metres)", path)
    return d


def read_mask(path: Path) -> np.ndarray:
    """Mask image (H, W) with its integer values (uint8/uint16 instance ids or 0/255)."""
    arr = np.asarray(_open(path))
    if arr.ndim == 3:
        arr = arr[..., 0]
    return arr


def write_png(path: Path, arr: np.ndarray) -> None:
    """Write uint8 (H, W[, 3]) or uint16 (H, W) as PNG, deterministically (no metadata)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(png_bytes(arr))
