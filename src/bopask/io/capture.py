"""Capture folder reader (SPEC): one RGB-D view from a user's own camera."""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from PIL import Image

from bopask.errors import InputError
from bopask.io.images import (
    int_key,
    parse_K,
    positive_number,
    read_depth_npy,
    read_depth_png,
    read_json,
    read_mask,
    read_rgb,
    valid_depth_m,
)

# depth_scale [mm per PNG unit] beyond these is no sensor's (BOP uses 0.1-1): far outside, float32 over/underflows.
DEPTH_SCALE_RANGE = (1e-3, 1e3)


@dataclass
class Capture:
    """A single RGB-D view. depth_m is 0 where invalid (NaN/inf/0 in the file)."""

    path: Path
    K: np.ndarray  # (3, 3)
    rgb: np.ndarray  # (H, W, 3) uint8
    depth_m: np.ndarray  # (H, W) float32 [m]
    instance_mask: np.ndarray | None = None  # (H, W) int, 0 = no object
    labels: dict[int, str] = field(default_factory=dict)
    depth_path: Path | None = None  # the file depth_m was read from
    mask_source: str = "file"  # "file" (mask.png), "segmented" (found without one), "none"

    @property
    def width(self) -> int:
        """Image width [px]."""
        return int(self.rgb.shape[1])

    @property
    def height(self) -> int:
        """Image height [px]."""
        return int(self.rgb.shape[0])

    @property
    def instance_ids(self) -> list[int]:
        """The non-zero ids of the instance mask, sorted ([] without a mask)."""
        if self.instance_mask is None:
            return []
        return [int(i) for i in np.unique(self.instance_mask) if i != 0]


def _first(folder: Path, names: tuple[str, ...]) -> Path | None:
    return next((folder / n for n in names if (folder / n).is_file()), None)


def is_capture_folder(path: Path) -> bool:
    """Whether `path` is a capture folder: it holds camera.json but no models/ (a BOP root may hold both)."""
    return (path / "camera.json").is_file() and not (path / "models").is_dir()


@contextmanager
def _reading(path: Path) -> Iterator[None]:
    """Reading `path`: a warning about lost values or an image near Pillow's decompression-bomb limit becomes
    InputError naming it (the readers themselves turn empty files and bombs into one); other warnings are
    silenced, since stderr holds one line at most."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for category in (RuntimeWarning, Image.DecompressionBombWarning):
            warnings.simplefilter("error", category)
        try:
            yield
        except Image.DecompressionBombWarning as e:
            raise InputError(f"image too large to decode ({e})", path) from None
        except RuntimeWarning as e:
            raise InputError(f"unusable values ({e})", path) from None


def check_intrinsics(K: np.ndarray, width: int, height: int, path: Path) -> None:
    """InputError naming `path` unless K (3, 3) [px] is a pinhole matrix bopask projects with: last row
    0 0 1 (a transposed cam_K fails here), no skew (projection ignores it) and the principal point
    inside the width×height image (a K of another resolution fails here)."""
    if not np.allclose(K[2], (0, 0, 1)) or K[1, 0] != 0:
        raise InputError(f"cam_K must be row-major [fx,0,cx, 0,fy,cy, 0,0,1], got {K.ravel().tolist()}", path)
    if abs(K[0, 1]) > 1e-6 * K[0, 0]:
        raise InputError(f"cam_K has skew {K[0, 1]} (its second entry): bopask models none, it must be 0", path)
    if not (0 <= K[0, 2] <= width and 0 <= K[1, 2] <= height):
        raise InputError(f"cam_K's principal point ({K[0, 2]}, {K[1, 2]}) lies outside the {width}x{height} "
                         "image: intrinsics of another resolution?", path)


def _depth_scale(cam: dict, path: Path) -> float:
    lo, hi = DEPTH_SCALE_RANGE
    scale = positive_number(cam.get("depth_scale", 1.0), "depth_scale", path)
    if not lo <= scale <= hi:
        raise InputError(f"depth_scale must lie in [{lo:g}, {hi:g}] mm per unit, got {scale:g}", path)
    return scale


def _mask(path: Path, size: tuple[int, int]) -> np.ndarray:
    """Instance ids (H, W) int64 of mask.png; InputError unless it is a lossless single-channel integer image
    of `size` (W, H) (a colour-coded mask, whose first channel is not the id, is refused)."""
    if path.is_dir():
        raise InputError("is a folder, not an image", path)
    mask = read_mask(path)
    with Image.open(path) as im:  # readable: read_mask checked it
        fmt, rgb = im.format, np.asarray(im) if im.mode in ("RGB", "RGBA") else None
    if fmt not in ("PNG", "TIFF"):
        raise InputError(f"mask must be a lossless PNG of instance ids, got {fmt}", path)
    if rgb is not None and not (np.all(rgb[..., 1] == mask) and np.all(rgb[..., 2] == mask)):
        raise InputError("mask is a colour image whose channels differ: instance ids must be one channel "
                         "(uint8 or uint16)", path)
    if not (np.issubdtype(mask.dtype, np.integer) or mask.dtype == bool):
        raise InputError(f"mask must hold integer instance ids, got {mask.dtype}", path)
    if mask.shape[::-1] != size:
        raise InputError(f"mask is {mask.shape[1]}x{mask.shape[0]}, rgb is {size[0]}x{size[1]}", path)
    return mask.astype(np.int64)


def _labels(path: Path) -> dict[int, str]:
    """labels.json as {instance id: description}; InputError unless keys are plain ids and values text (an
    empty one names nothing: the object is described from the image, as one without a label)."""
    raw = read_json(path)
    if not isinstance(raw, dict):
        raise InputError('must map instance ids to descriptions: {"1": "..."}', path)
    labels = {}
    for k, v in raw.items():
        iid = int_key(k, "instance id", path)
        if not isinstance(v, str):
            raise InputError(f"description of instance {k} must be text, got {v!r}", path)
        labels[iid] = v.strip()
    return labels


def load_capture(folder: str | Path) -> Capture:
    """Read camera.json, rgb.png|jpg, depth.png|npy and optional mask.png / labels.json."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError("capture folder does not exist", folder)
    cam_path = folder / "camera.json"
    cam = read_json(cam_path)
    if not isinstance(cam, dict) or "cam_K" not in cam:
        raise InputError("needs a cam_K entry", cam_path)
    with _reading(cam_path):
        K = parse_K(cam["cam_K"], cam_path)
    scale = _depth_scale(cam, cam_path)
    rgb_path = _first(folder, ("rgb.png", "rgb.jpg", "rgb.jpeg"))
    if rgb_path is None:
        raise InputError("no rgb.png or rgb.jpg", folder / "rgb.png")
    with _reading(rgb_path):
        rgb = read_rgb(rgb_path)
    depth_path = _first(folder, ("depth.png", "depth.npy"))
    if depth_path is None:
        raise InputError("no depth.png or depth.npy", folder / "depth.png")
    with _reading(depth_path):
        depth = read_depth_npy(depth_path) if depth_path.suffix == ".npy" else read_depth_png(depth_path, scale)
    if depth.shape != rgb.shape[:2]:
        raise InputError(f"{depth_path.name} is {depth.shape[1]}x{depth.shape[0]} but {rgb_path.name} is "
                         f"{rgb.shape[1]}x{rgb.shape[0]}: they must be aligned, of one size", depth_path)
    check_intrinsics(K, rgb.shape[1], rgb.shape[0], cam_path)
    depth = valid_depth_m(depth, depth_path)
    mask_path = folder / "mask.png"
    mask = None
    if mask_path.exists():
        with _reading(mask_path):
            mask = _mask(mask_path, (rgb.shape[1], rgb.shape[0]))
    lab_path = folder / "labels.json"
    labels = _labels(lab_path) if lab_path.is_file() else {}
    return Capture(folder, K, rgb, depth, mask, labels, depth_path, "file" if mask is not None else "none")
