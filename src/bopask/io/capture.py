"""Capture folder reader (SPEC): one RGB-D view from a user's own camera."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bopask.errors import InputError
from bopask.io.images import (
    parse_K,
    positive_number,
    read_depth_npy,
    read_depth_png,
    read_json,
    read_mask,
    read_rgb,
    valid_depth_m,
)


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


def load_capture(folder: str | Path) -> Capture:
    """Read camera.json, rgb.png|jpg, depth.png|npy and optional mask.png / labels.json."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError("capture folder does not exist", folder)
    cam_path = folder / "camera.json"
    cam = read_json(cam_path)
    if not isinstance(cam, dict) or "cam_K" not in cam:
        raise InputError("needs a cam_K entry", cam_path)
    K = parse_K(cam["cam_K"], cam_path)
    scale = positive_number(cam.get("depth_scale", 1.0), "depth_scale", cam_path)
    rgb_path = _first(folder, ("rgb.png", "rgb.jpg", "rgb.jpeg"))
    if rgb_path is None:
        raise InputError("no rgb.png or rgb.jpg", folder / "rgb.png")
    rgb = read_rgb(rgb_path)
    depth_path = _first(folder, ("depth.png", "depth.npy"))
    if depth_path is None:
        raise InputError("no depth.png or depth.npy", folder / "depth.png")
    depth = read_depth_npy(depth_path) if depth_path.suffix == ".npy" else read_depth_png(depth_path, scale)
    if depth.shape != rgb.shape[:2]:
        raise InputError(f"depth is {depth.shape[1]}x{depth.shape[0]}, rgb is {rgb.shape[1]}x{rgb.shape[0]}",
                         depth_path)
    depth = valid_depth_m(depth, depth_path)
    mask = None
    mask_path = folder / "mask.png"
    if mask_path.is_file():
        mask = read_mask(mask_path).astype(np.int64)
        if mask.shape != rgb.shape[:2]:
            raise InputError(f"mask is {mask.shape[1]}x{mask.shape[0]}, rgb is {rgb.shape[1]}x{rgb.shape[0]}",
                             mask_path)
    labels: dict[int, str] = {}
    lab_path = folder / "labels.json"
    if lab_path.is_file():
        raw = read_json(lab_path)
        if not isinstance(raw, dict):
            raise InputError('must map instance ids to descriptions: {"1": "..."}', lab_path)
        try:
            labels = {int(k): str(v) for k, v in raw.items()}
        except ValueError:
            raise InputError("instance ids must be integers", lab_path) from None
    return Capture(folder, K, rgb, depth, mask, labels, depth_path)
