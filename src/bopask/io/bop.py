"""BOP dataset reader: root → splits → scenes → frames, lazily, in metres.

Handles the classic layout (`scene_camera.json`, `rgb/`, `depth/`, `mask/`, `mask_visib/`) and the
multi-sensor one (`scene_camera_{sensor}.json`, `rgb_{sensor}/`, ...). scene_gt, scene_gt_info and
masks are optional (BOP test splits ship no GT). Each scene's JSON files are parsed once.
"""

from __future__ import annotations

import math
import os
import re
from collections import OrderedDict
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from bopask.errors import InputError
from bopask.geometry import invert_T, is_rotation, make_T, project
from bopask.io.images import (
    HIGH_BIT_MODES,
    RGB_EXTS,
    image_header,
    int_key,
    json_numbers,
    parse_K,
    positive_number,
    read_depth_png,
    read_json,
    read_mask,
    read_rgb,
    valid_depth_m,
    verify_image,
)
from bopask.io.models import ModelSet

_SCENE_RE = re.compile(r"^\d{6}$")
# Scenes kept parsed (the most recently read): a run over thousands of scenes holds a few, not all (~20 KB of
# parsed JSON and frames per frame); one read again after it left is parsed again, to the same frames.
SCENE_CACHE = 8
_CAM_RE = re.compile(r"^scene_camera(?:_(?P<sensor>.+))?\.json$")


# An object centre nearer than this to the camera [m] means translations in metres, not millimetres.
MIN_OBJECT_Z_M = 0.01
# An object centre farther than this from the camera [m] is no table-top scene: units or values are wrong.
MAX_OBJECT_DIST_M = 100.0
# Depth at the objects may differ from their GT distance by this factor before the units are suspect.
MAX_DEPTH_GT_RATIO = 4.0


def present(path: Path) -> bool:
    """Whether anything is at `path` (also a directory or a dangling symlink): reading it then names the
    problem instead of the file being taken for absent."""
    return os.path.lexists(path)


def with_sensor(name: str, sensor: str | None) -> str:
    """BOP's multi-sensor naming: `name_sensor` (`rgb_cam1`, `scene_gt_cam1`, `test_cam1`), or `name` alone."""
    return f"{name}_{sensor}" if sensor else name


def frame_key(dataset: str, split: str, sensor: str | None, scene_id: int, im_id: int) -> str:
    """`dataset/split/scene/im` (Frame.key) without reading the frame."""
    return f"{dataset}/{with_sensor(split, sensor)}/{scene_id:06d}/{im_id:06d}"


@dataclass(frozen=True)
class Camera:
    """Intrinsics and, when the dataset gives them, extrinsics of one frame."""

    K: np.ndarray  # (3, 3) [px]
    width: int
    height: int
    depth_scale: float  # depth PNG value × depth_scale = millimetres
    T_cam_from_world: np.ndarray | None = None  # (4, 4) [m], from cam_R_w2c / cam_t_w2c


@dataclass(frozen=True)
class GtInfo:
    """scene_gt_info.json entry as bop_toolkit computes it (boxes [x, y, w, h] in px)."""

    bbox_obj: tuple[int, int, int, int]
    bbox_visib: tuple[int, int, int, int]
    px_count_all: int
    px_count_valid: int
    px_count_visib: int
    visib_fract: float


@dataclass(frozen=True)
class Instance:
    """One annotated object in a frame; `gt_idx` is its index in the frame's scene_gt list."""

    obj_id: int
    gt_idx: int
    T_cam_from_model: np.ndarray  # (4, 4) [m]
    gt_info: GtInfo | None = None


@dataclass
class Frame:
    """One image of a scene with its camera, GT instances and file paths."""

    dataset: str
    split: str
    scene_id: int
    im_id: int
    sensor: str | None
    camera: Camera
    instances: tuple[Instance, ...]
    scene_dir: Path
    rgb_path: Path
    depth_path: Path | None
    rgb_8bit: bool = True  # False: a 16/32-bit gray image, which read_rgb scales and OUT holds as an 8-bit PNG

    @property
    def key(self) -> str:
        """Stable identifier `dataset/split/scene/im`, as used in record ids; a multi-sensor split's sensor
        joins the split part (`test_photoneo`) so two sensors' images never share an id."""
        return frame_key(self.dataset, self.split, self.sensor, self.scene_id, self.im_id)

    @property
    def has_depth(self) -> bool:
        """Whether the frame has a depth PNG."""
        return self.depth_path is not None

    def rgb(self) -> np.ndarray:
        """RGB (H, W, 3) uint8."""
        return read_rgb(self.rgb_path)

    def depth_m(self) -> np.ndarray | None:
        """Depth (H, W) float32 [m] (0 = invalid), or None when the frame has no depth file."""
        if self.depth_path is None:
            return None
        d = read_depth_png(self.depth_path, self.camera.depth_scale)
        if d.shape != (self.camera.height, self.camera.width):
            raise InputError(f"depth is {d.shape[1]}x{d.shape[0]}, rgb is {self.camera.width}x"
                             f"{self.camera.height}", self.depth_path)
        return d

    def check(self) -> None:
        """Decode every image of the frame and check it against the camera and the GT poses; InputError
        naming the first bad file (unreadable or truncated, wrong size, depth with no valid pixel or in
        units that disagree with scene_gt)."""
        # Whole-file checks, not decodes, where the pixels are not needed here: each image is decoded once.
        verify_image(self.rgb_path)
        d = self.depth_m()
        if d is not None:
            self._check_depth_units(valid_depth_m(d, self.depth_path))
        size = (self.camera.width, self.camera.height)
        for inst in self.instances:
            for visible in (True, False):
                p = self.mask_path(inst.gt_idx, visible)
                if present(p):
                    verify_image(p, size)

    def _check_depth_units(self, depth_m: np.ndarray) -> None:
        """Depth at the projected object centres (or, when none lands on a valid pixel, the whole image)
        against their GT distance: a factor over MAX_DEPTH_GT_RATIO means mixed units."""
        if not self.instances:
            return
        t = np.array([i.T_cam_from_model[:3, 3] for i in self.instances])
        uv = np.floor(project(t, self.camera.K)).astype(int)  # centres are in front: scene_gt checks z > 0
        ok = (uv[:, 0] >= 0) & (uv[:, 0] < self.camera.width) & (uv[:, 1] >= 0) & (uv[:, 1] < self.camera.height)
        at = depth_m[uv[ok, 1], uv[ok, 0]]
        at = at[at > 0] if np.any(at > 0) else depth_m[depth_m > 0]
        d, z = float(np.median(at)), float(np.median(t[:, 2]))
        if not 1 / MAX_DEPTH_GT_RATIO <= d / z <= MAX_DEPTH_GT_RATIO:
            raise InputError(f"depth at the objects is {d:.3g} m but scene_gt puts them at {z:.3g} m: "
                             "depth_scale or units disagree", self.depth_path)

    def _mask_dir(self, visible: bool) -> Path:
        return self.scene_dir / with_sensor("mask_visib" if visible else "mask", self.sensor)

    def mask_path(self, gt_idx: int, visible: bool = True) -> Path:
        """Where BOP keeps instance gt_idx's mask (mask_visib/ when visible, else mask/), present or not."""
        return self._mask_dir(visible) / f"{self.im_id:06d}_{gt_idx:06d}.png"

    def has_masks(self, visible: bool = True) -> bool:
        """Whether every GT instance of the frame has its mask file (False for a frame without instances)."""
        return bool(self.instances) and all(present(self.mask_path(i.gt_idx, visible)) for i in self.instances)

    def mask(self, gt_idx: int, visible: bool = True) -> np.ndarray | None:
        """BOP mask file of instance gt_idx as bool (H, W), or None when the file is absent."""
        p = self.mask_path(gt_idx, visible)
        if not present(p):
            return None
        m = read_mask(p) > 0
        if m.shape != (self.camera.height, self.camera.width):
            raise InputError(f"mask is {m.shape[1]}x{m.shape[0]}, image is {self.camera.width}x"
                             f"{self.camera.height}", p)
        return m


def _obj_id(raw: object) -> int:
    """A JSON obj_id as an int; ValueError unless it is an integer (1 or 1.0, not "1", true or 1.5)."""
    if isinstance(raw, bool) or not isinstance(raw, int | float) or raw != int(raw):
        raise ValueError(raw)
    return int(raw)


def _gt_info(e: object, path: Path, what: str) -> GtInfo:
    """One scene_gt_info entry; InputError naming `path` unless its boxes are 4 integers with non-negative
    size (or bop_toolkit's [-1, -1, -1, -1] for no pixel), its counts non-negative integers and visib_fract
    in [0, 1]."""
    try:
        # Plain lists of floats: a frame's few entries are checked far faster without numpy.
        boxes = [json_numbers(e[k], 4).tolist() for k in ("bbox_obj", "bbox_visib")]  # type: ignore[index]
        counts = json_numbers([e[k] for k in ("px_count_all", "px_count_valid", "px_count_visib")], 3).tolist()  # type: ignore[index]
        visib = float(json_numbers(e["visib_fract"], 1)[0])  # type: ignore[index]
    except (KeyError, TypeError, ValueError):
        raise InputError(f"{what}: malformed entry (needs bbox_obj, bbox_visib, px_count_*, visib_fract numbers)",
                         path) from None
    for name, b in zip(("bbox_obj", "bbox_visib"), boxes, strict=True):
        if not all(math.isfinite(x) and x == round(x) for x in b) or not (min(b[2:]) >= 0 or all(x == -1 for x in b)):
            raise InputError(f"{what}: {name} must be [x, y, w, h] integers with w, h >= 0, got {b}", path)
    if not all(math.isfinite(c) and c >= 0 and c == round(c) for c in counts):
        raise InputError(f"{what}: px_count_* must be non-negative integers, got {counts}", path)
    if not 0 <= visib <= 1:
        raise InputError(f"{what}: visib_fract must lie in [0, 1], got {visib}", path)
    bo, bv = (tuple(int(x) for x in b) for b in boxes)
    return GtInfo(bo, bv, int(counts[0]), int(counts[1]), int(counts[2]), visib)  # type: ignore[arg-type]


def _parse_Rt(R_raw: object, t_raw: object, path: Path, what: str) -> np.ndarray:
    """4x4 [m] from BOP's row-major R and t [mm]; rejects non-rotations."""
    try:
        R = json_numbers(R_raw, 9).reshape(3, 3)
        t = json_numbers(t_raw, 3) * 1e-3
    except ValueError:
        raise InputError(f"{what}: rotation must hold 9 and translation 3 numbers", path) from None
    # Real releases store rotations to 8 decimals and some drift by ~0.5% (LM-O): allow 5%.
    if not is_rotation(R, tol=0.05):
        raise InputError(f"{what}: rotation is not a rotation (det {np.linalg.det(R):.3f})", path)
    if not np.all(np.isfinite(t)):
        raise InputError(f"{what}: translation is not finite", path)
    # Kept as stored (not re-orthonormalised): bop_toolkit projects and renders with R as given.
    return make_T(R, t)


class Scene:
    """One scene folder (for one sensor); JSON parsed on first access, once."""

    def __init__(self, dataset: str, split: str, scene_dir: Path, sensor: str | None) -> None:
        self.dataset = dataset
        self.split = split
        self.dir = scene_dir
        self.scene_id = int(scene_dir.name)
        self.sensor = sensor
        self._frames: dict[int, Frame] = {}

    def _json_path(self, stem: str) -> Path:
        return self.dir / f"{with_sensor(stem, self.sensor)}.json"

    def _img_dir(self, stem: str) -> Path:
        return self.dir / with_sensor(stem, self.sensor)

    @cached_property
    def _camera_raw(self) -> dict:
        p = self._json_path("scene_camera")
        d = read_json(p)
        if not isinstance(d, dict):
            raise InputError("must map image ids to camera entries", p)
        return d

    def _optional_json(self, stem: str, what: str) -> dict:
        """The scene's `stem` JSON file as a dict ({} when absent); InputError saying it must map image ids
        to `what` when it is not an object."""
        p = self._json_path(stem)
        if not present(p):
            return {}
        d = read_json(p)
        if not isinstance(d, dict):
            raise InputError(f"must map image ids to {what}", p)
        return d

    @cached_property
    def _gt_raw(self) -> dict:
        return self._optional_json("scene_gt", "lists of poses")

    @cached_property
    def _gt_info_raw(self) -> dict:
        return self._optional_json("scene_gt_info", "lists of entries")

    @cached_property
    def camera_ids(self) -> list[int]:
        """Image ids of scene_camera alone, sorted (readable when scene_gt is not)."""
        return sorted(int_key(k, "image id", self._json_path("scene_camera")) for k in self._camera_raw)

    @cached_property
    def im_ids(self) -> list[int]:
        """Image ids of the scene, sorted: those of scene_camera and of scene_gt / scene_gt_info too, so a frame
        posed but without a camera is reported (as it is read), not silently dropped. InputError naming the
        file of a key that is not an image id."""
        ids = set(self.camera_ids)
        for stem, raw in (("scene_gt", self._gt_raw), ("scene_gt_info", self._gt_info_raw)):
            ids |= {int_key(k, "image id", self._json_path(stem)) for k in raw}
        return sorted(ids)

    def load(self) -> None:
        """Parse the scene's JSON files now; InputError naming a missing, corrupt or frameless one."""
        if not self._camera_raw or not self.im_ids:
            raise InputError("holds no frame", self._json_path("scene_camera"))
        _ = self._gt_raw, self._gt_info_raw

    def _find_image(self, stem: str, im_id: int) -> Path | None:
        d = self._img_dir(stem)
        for ext in RGB_EXTS:
            p = d / f"{im_id:06d}{ext}"
            if present(p):
                return p
        return None

    def gt_obj_ids(self, im_id: int) -> list[int]:
        """obj_id of each GT instance of frame `im_id`, read from scene_gt alone (no checks, no image opened:
        for frames `frame` has already accepted)."""
        return [int(g["obj_id"]) for g in self._gt_raw.get(str(im_id), [])]

    def frame(self, im_id: int) -> Frame:
        """Frame `im_id` with camera, instances, and the paths of its images (parsed and checked once: the
        Frame holds no pixels, and forked workers inherit the frames their parent has read)."""
        if im_id not in self._frames:
            self._frames[im_id] = self._parse_frame(im_id)
        return self._frames[im_id]

    def _parse_frame(self, im_id: int) -> Frame:
        cam_path = self._json_path("scene_camera")
        c = self._camera_raw.get(str(im_id))
        if c is None:
            raise InputError(f"no camera for image {im_id}", cam_path)
        if not isinstance(c, dict) or "cam_K" not in c:
            raise InputError(f"frame {im_id}: entry has no cam_K", cam_path)
        K = parse_K(c["cam_K"], cam_path, f"frame {im_id}")
        depth_scale = positive_number(c.get("depth_scale", 1.0), f"frame {im_id}: depth_scale", cam_path)
        T_cw = None
        if "cam_R_w2c" in c and "cam_t_w2c" in c:
            T_cw = _parse_Rt(c["cam_R_w2c"], c["cam_t_w2c"], cam_path, f"frame {im_id} cam_R_w2c")
        rgb = self._find_image("rgb", im_id) or self._find_image("gray", im_id)
        if rgb is None:
            raise InputError(f"no rgb or gray image for frame {im_id}", self._img_dir("rgb"))
        (W, H), mode = image_header(rgb)
        depth = self._img_dir("depth") / f"{im_id:06d}.png"
        gt_path, info_path = self._json_path("scene_gt"), self._json_path("scene_gt_info")
        gts = self._gt_raw.get(str(im_id), [])
        infos = self._gt_info_raw.get(str(im_id), [])
        if not isinstance(gts, list):
            raise InputError(f"frame {im_id}: entry must be a list", gt_path)
        if not isinstance(infos, list):
            raise InputError(f"frame {im_id}: entry must be a list", info_path)
        if infos and len(infos) != len(gts):
            raise InputError(f"frame {im_id}: {len(infos)} entries but scene_gt has {len(gts)}", info_path)
        insts = []
        for k, g in enumerate(gts):
            try:
                oid = _obj_id(g["obj_id"])
                T = _parse_Rt(g["cam_R_m2c"], g["cam_t_m2c"], gt_path, f"frame {im_id} instance {k}")
            except (KeyError, TypeError, ValueError):
                raise InputError(f"frame {im_id} instance {k}: needs obj_id (an integer), cam_R_m2c, cam_t_m2c",
                                 gt_path) from None
            z, dist = float(T[2, 3]), float(np.linalg.norm(T[:3, 3]))
            if dist > MAX_OBJECT_DIST_M:
                raise InputError(f"frame {im_id} instance {k} (object {oid}): centre {dist:.3g} m from the camera, "
                                 f"beyond {MAX_OBJECT_DIST_M:g} m: cam_t_m2c must be in millimetres", gt_path)
            if z <= 0:
                raise InputError(f"frame {im_id} instance {k} (object {oid}): centre is behind the camera "
                                 f"(z = {z:.3f} m)", gt_path)
            if z < MIN_OBJECT_Z_M:
                raise InputError(f"frame {im_id} instance {k} (object {oid}): centre only {z * 1e3:.2f} mm in "
                                 "front of the camera: cam_t_m2c must be in millimetres", gt_path)
            gi = _gt_info(infos[k], info_path, f"frame {im_id} instance {k}") if infos else None
            insts.append(Instance(oid, k, T, gi))
        return Frame(self.dataset, self.split, self.scene_id, im_id, self.sensor,
                     Camera(K, W, H, depth_scale, T_cw), tuple(insts), self.dir, rgb,
                     depth if present(depth) else None, mode not in HIGH_BIT_MODES)

    def frames(self) -> list[Frame]:
        """Every frame of the scene, in image-id order."""
        return [self.frame(i) for i in self.im_ids]


@dataclass(frozen=True)
class FrameMiss:
    """A requested frame that yields nothing, and why."""

    scene_id: int
    sensor: str | None
    im_id: int
    reason: str


@dataclass(frozen=True)
class FrameSelection:
    """The frames of one scene (and sensor) that a run covers, and the requested ones it lacks."""

    scene_id: int
    sensor: str | None
    im_ids: list[int]
    misses: list[FrameMiss]


class BopDataset:
    """A BOP dataset root: `models/` (or `models_eval/`) and split folders of scene folders."""

    def __init__(self, root: str | Path, name: str | None = None) -> None:
        self.root = Path(root)
        if not self.root.is_dir():
            raise InputError("dataset root is not a folder", self.root)
        self.name = name or self.root.name
        self._scenes: OrderedDict[tuple[str, int, str | None], Scene] = OrderedDict()  # SCENE_CACHE, last read last

    @cached_property
    def models(self) -> ModelSet:
        """The object models (models/ preferred; models_eval/ when that is all there is)."""
        for sub in ("models", "models_eval"):
            if present(self.root / sub / "models_info.json"):
                return ModelSet(self.root / sub)
        raise InputError("no models/models_info.json", self.root / "models")

    @property
    def has_models(self) -> bool:
        """Whether models/ (or models_eval/) holds a models_info.json."""
        return any(present(self.root / s / "models_info.json") for s in ("models", "models_eval"))

    def splits(self) -> list[str]:
        """Folders holding at least one scene folder (six digits); a scene without its camera file is an
        error when read, not silently ignored."""
        out = []
        for d in sorted(p for p in self.root.iterdir() if p.is_dir()):
            if any(s.is_dir() and _SCENE_RE.match(s.name) for s in d.iterdir()):
                out.append(d.name)
        return out

    def scene_sensors(self, split: str, scene_id: int, sensors: list[str | None]) -> list[str | None]:
        """Those of `sensors` whose camera file scene `scene_id` holds; [None] when it holds none of any sensor
        (so reading it names the missing scene_camera.json) and no other sensor's either."""
        d = self.root / split / f"{scene_id:06d}"
        # present(), not is_file(): a camera "file" that is a folder must be read (and reported), not passed over.
        found = [s for s in sensors if present(d / f"{with_sensor('scene_camera', s)}.json")]
        if found or any(d.glob("scene_camera*.json")):
            return found
        return [None]

    def select(self, split: str, scene_id: int, sensor: str | None = None, frames: list[int] | None = None
               ) -> FrameSelection:
        """The image ids of scene `scene_id` (as `sensor` saw it) among `frames` (None: all), in scene order,
        and the requested ones it does not have. InputError when the scene cannot be read."""
        ids = self.scene(split, scene_id, sensor).im_ids
        if frames is None:
            return FrameSelection(scene_id, sensor, ids, [])
        have, wanted = set(ids), set(frames)
        return FrameSelection(scene_id, sensor, [i for i in ids if i in wanted],
                              [FrameMiss(scene_id, sensor, int(i), "not in the scene") for i in frames if i not in have])

    def sensors(self, split: str) -> list[str | None]:
        """Sensors of a split: [None] for the classic layout, else the `{sensor}` suffixes."""
        found: set[str | None] = set()
        for s in self.scene_dirs(split):
            for f in s.iterdir():
                m = _CAM_RE.match(f.name)
                if m:
                    found.add(m.group("sensor"))
        # No camera file at all: the classic layout, so reading the scene names the missing file.
        return sorted(found, key=lambda x: "" if x is None else x) or [None]

    def scene_dirs(self, split: str) -> list[Path]:
        """The split's scene folders (six-digit names), sorted; InputError naming the splits when absent."""
        d = self.root / split
        if not d.is_dir():
            raise InputError(f"no split {split!r} (have {self.splits()})", d)
        return sorted(p for p in d.iterdir() if p.is_dir() and _SCENE_RE.match(p.name))

    def scene_ids(self, split: str) -> list[int]:
        """The split's scene ids, sorted."""
        return [int(p.name) for p in self.scene_dirs(split)]

    def scene(self, split: str, scene_id: int, sensor: str | None = None) -> Scene:
        """Scene `scene_id` of `split` (cached: the last SCENE_CACHE read); sensor None picks the classic files,
        or the first sensor when the scene has only suffixed ones. InputError naming the valid scenes when it
        does not exist."""
        key = (split, scene_id, sensor)
        if key in self._scenes:
            self._scenes.move_to_end(key)
        else:
            d = self.root / split / f"{scene_id:06d}"
            if not d.is_dir():
                raise InputError(f"no scene {scene_id} in split {split!r} (have {self.scene_ids(split)})", d)
            if sensor is None and not present(d / "scene_camera.json"):
                sens = [s for s in self.sensors(split) if s is not None]
                if sens:
                    sensor = sens[0]
            self._scenes[key] = Scene(self.name, split, d, sensor)
            while len(self._scenes) > SCENE_CACHE:
                self._scenes.popitem(last=False)
        return self._scenes[key]


def T_world_from_cam(camera: Camera) -> np.ndarray | None:
    """World pose of the camera (4, 4) when the dataset gives cam_R_w2c/cam_t_w2c."""
    return None if camera.T_cam_from_world is None else invert_T(camera.T_cam_from_world)
