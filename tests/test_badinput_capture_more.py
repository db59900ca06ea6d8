"""More bad input, of other kinds than tests/test_badinput_corpus.py: capture folders whose camera.json,
rgb, depth, mask or labels are malformed in ways the corpus does not try, and dataset folders and
predictions that `score`, `export` and `report` must refuse in one line (exit 2), never with a traceback,
a warning on stderr, a half-written output, or a silently wrong result."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from helpers_badinput import (
    _edit,
    _npy,
    _png,
    assert_exit2,
    base_capture,
    base_tree,
    cli,
    generated,
    no_temporaries,
)

# The corpus's fixtures, used here by name: its synthetic tree, the capture made of it and its dataset.
__all__ = ["base_capture", "base_tree", "generated"]

K = [150.0, 0, 80, 0, 150.0, 60, 0, 0, 1]


def _cam_text(c: Path, text: str) -> None:
    (c / "camera.json").write_text(text)


def _camera(c: Path, **kw: object) -> None:
    _edit(c / "camera.json", lambda d: d.update(kw))


def _arr(c: Path, name: str) -> np.ndarray:
    return np.asarray(Image.open(c / name))


def _depth_m(c: Path) -> np.ndarray:
    return _arr(c, "depth.png").astype(np.float32) * 1e-3


def _npy_bytes(c: Path, data: bytes) -> None:
    (c / "depth.png").unlink()
    (c / "depth.npy").write_bytes(data)


def _labels(c: Path, text: str) -> None:
    (c / "labels.json").write_text(text)


def _exif_rotated_jpg(c: Path) -> None:
    """An rgb.jpg whose pixels are stored rotated (120 wide, 160 high) with an EXIF orientation tag."""
    im = Image.open(c / "rgb.png").transpose(Image.Transpose.ROTATE_90)
    (c / "rgb.png").unlink()
    ex = Image.Exif()
    ex[0x0112] = 6
    im.save(c / "rgb.jpg", exif=ex)


# Each case: exit 2, one stderr line naming the file (and, where given, the problem).
CAPTURE: dict[str, tuple[Callable[[Path], None], str, str]] = {
    "cam_K of numeric strings": (lambda c: _camera(c, cam_K=[str(v) for v in K]), "camera.json", "cam_K"),
    "cam_K of booleans": (lambda c: _camera(c, cam_K=[True, False, True, False, True, True, False, False, True]),
                          "camera.json", "cam_K"),
    "cam_K null": (lambda c: _camera(c, cam_K=None), "camera.json", "cam_K"),
    "cam_K transposed (column-major)": (lambda c: _camera(c, cam_K=[150.0, 0, 0, 0, 150.0, 0, 80, 60, 1]),
                                        "camera.json", "row-major"),
    "cam_K with skew": (lambda c: _camera(c, cam_K=[150.0, 40, 80, 0, 150.0, 60, 0, 0, 1]), "camera.json", "skew"),
    "cam_K of another resolution": (lambda c: _camera(c, cam_K=[600.0, 0, 320, 0, 600.0, 240, 0, 0, 1]),
                                    "camera.json", "principal point"),
    "cam_K overflowing": (lambda c: _camera(c, cam_K=[1e308, 0, 80, 0, 1e308, 60, 0, 0, 1]), "camera.json", ""),
    "duplicate cam_K": (lambda c: _cam_text(c, '{"cam_K": [0,0,0,0,0,0,0,0,0], "cam_K": %s}' % json.dumps(K)),
                        "camera.json", "twice"),
    "0-byte camera.json": (lambda c: _cam_text(c, ""), "camera.json", ""),
    "camera.json is null": (lambda c: _cam_text(c, "null"), "camera.json", "cam_K"),
    "depth_scale 0": (lambda c: _camera(c, depth_scale=0), "camera.json", "depth_scale"),
    "depth_scale Infinity": (lambda c: _cam_text(c, '{"cam_K": %s, "depth_scale": Infinity}' % json.dumps(K)),
                             "camera.json", "depth_scale"),
    "depth_scale NaN": (lambda c: _cam_text(c, '{"cam_K": %s, "depth_scale": NaN}' % json.dumps(K)),
                        "camera.json", "depth_scale"),
    "depth_scale true": (lambda c: _camera(c, depth_scale=True), "camera.json", "depth_scale"),
    "depth_scale 1e300": (lambda c: _camera(c, depth_scale=1e300), "camera.json", "depth_scale"),
    "rgb 1x1": (lambda c: _png(c / "rgb.png", np.zeros((1, 1, 3), np.uint8)), "rgb.png", "1x1"),
    "rgb EXIF-rotated jpg": (_exif_rotated_jpg, "rgb.jpg", "120x160"),
    "rgb too large to decode": (lambda c: _png(c / "rgb.png", np.zeros((12000, 16000), np.uint8)), "rgb.png", "large"),
    "depth 8-bit png": (lambda c: _png(c / "depth.png", (_arr(c, "depth.png") // 4).clip(0, 255).astype(np.uint8)),
                        "depth.png", ""),
    "depth.npy 0 bytes": (lambda c: _npy_bytes(c, b""), "depth.npy", ""),
    "depth.npy a pickle": (lambda c: ((c / "depth.png").unlink(),
                                      np.save(c / "depth.npy", np.array([{"a": 1}], dtype=object), allow_pickle=True)),
                           "depth.npy", "pickle"),
    "depth.npy complex": (lambda c: _npy(c, _depth_m(c).astype(np.complex64)), "depth.npy", ""),
    "depth.npy zero-length": (lambda c: _npy(c, np.zeros((0, 0), np.float32)), "depth.npy", ""),
    "depth.npy all negative": (lambda c: _npy(c, -_depth_m(c)), "depth.npy", "no valid pixel"),
    "depth.npy transposed": (lambda c: _npy(c, np.ascontiguousarray(_depth_m(c).T)), "depth.npy", "rgb.png"),
    "mask colour-coded RGB": (lambda c: _png(c / "mask.png", np.dstack([_arr(c, "mask.png") * 80,
                                                                        _arr(c, "mask.png") * 10,
                                                                        (_arr(c, "mask.png") > 0) * 255]).astype(np.uint8)),
                              "mask.png", "colour"),
    "mask saved as JPEG": (lambda c: Image.fromarray(_arr(c, "mask.png")).save(c / "mask.png", format="JPEG"),
                           "mask.png", "JPEG"),
    "mask of floats": (lambda c: Image.fromarray(_arr(c, "mask.png").astype(np.float32) + 0.5).save(
        c / "mask.png", format="TIFF"), "mask.png", "integer"),
    "mask.png a folder": (lambda c: ((c / "mask.png").unlink(), (c / "mask.png").mkdir()), "mask.png", "folder"),
    "labels non-string values": (lambda c: _labels(c, '{"1": 5, "2": null, "3": ["x"]}'), "labels.json", "text"),
    "labels padded id": (lambda c: _labels(c, '{" 1": "a", "01": "b"}'), "labels.json", "' 1'"),
    "labels negative id": (lambda c: _labels(c, '{"-1": "a"}'), "labels.json", "'-1'"),
    "labels 0 bytes": (lambda c: _labels(c, ""), "labels.json", ""),
}


def _broken(base: Path, tmp: Path, breaker: Callable[[Path], None]) -> Path:
    cap = tmp / "cap"
    shutil.copytree(base, cap)
    breaker(cap)
    return cap


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(CAPTURE))
def test_world_refuses(base_capture: Path, tmp_path: Path, capsys: pytest.CaptureFixture, case: str) -> None:
    breaker, names, why = CAPTURE[case]
    r = cli(capsys, "world", _broken(base_capture, tmp_path, breaker), "--json")
    assert_exit2(r, names)
    assert why in r.err


@pytest.mark.parametrize("command", ["grasps", "plan", "ask"])
@pytest.mark.parametrize("case", ["depth.npy 0 bytes", "mask colour-coded RGB", "labels non-string values",
                                  "cam_K with skew"])
def test_other_commands_refuse(base_capture: Path, tmp_path: Path, capsys: pytest.CaptureFixture,
                               command: str, case: str) -> None:
    breaker, names, _ = CAPTURE[case]
    extra = {"grasps": (), "plan": ("--from", 1, "--to", 2), "ask": ("--out", tmp_path / "out")}[command]
    assert_exit2(cli(capsys, command, _broken(base_capture, tmp_path, breaker), "--json", *extra), names)
    assert not (tmp_path / "out").exists()


# Each case: accepted (exit 0, one JSON object, nothing on stderr), with the original's table normal and
# camera height (the in-plane axis follows the inliers, which a few invalid pixels move).
ACCEPTED: dict[str, Callable[[Path], None]] = {
    "nested 3x3 cam_K": lambda c: _camera(c, cam_K=np.reshape(K, (3, 3)).tolist()),
    "extra unknown keys": lambda c: _camera(c, width=160, height=120, note="phone", cam_R_w2c=None),
    "camera.json with a BOM": lambda c: (c / "camera.json").write_bytes(b"\xef\xbb\xbf" + (c / "camera.json").read_bytes()),
    "rgb RGBA": lambda c: _png(c / "rgb.png", np.dstack([_arr(c, "rgb.png"), np.full((120, 160), 255, np.uint8)])),
    "rgb palette": lambda c: Image.open(c / "rgb.png").convert("P").save(c / "rgb.png"),
    "rgb 16-bit gray": lambda c: _png(c / "rgb.png", (_arr(c, "rgb.png")[..., 0].astype(np.uint16) * 257)),
    "rgb CMYK jpg": lambda c: (Image.open(c / "rgb.png").convert("CMYK").save(c / "rgb.jpg"), (c / "rgb.png").unlink()),
    "depth.npy with a few NaN and inf": lambda c: _npy(c, np.where(np.arange(160) < 5, np.nan, _depth_m(c)).astype(np.float32)),
    "depth.npy float16": lambda c: _npy(c, _depth_m(c).astype(np.float16)),
    "depth.npy big-endian float64": lambda c: _npy(c, _depth_m(c).astype(">f8")),
    "mask gray as RGB": lambda c: _png(c / "mask.png", np.dstack([_arr(c, "mask.png")] * 3)),
    "symlinked files": lambda c: [((c / n).rename(c.parent / n), (c / n).symlink_to(c.parent / n))
                                  for n in ("camera.json", "rgb.png", "depth.png")],
    "labels with a BOM": lambda c: (c / "labels.json").write_bytes(b"\xef\xbb\xbf" + (c / "labels.json").read_bytes()),
    "labels naming absent ids": lambda c: _labels(c, '{"1": "a", "2": "b", "3": "c", "9": "not in view"}'),
}


@pytest.fixture(scope="module")
def base_world(base_capture: Path) -> list:
    from bopask.world.run import WorldConfig, world

    return world(WorldConfig(base_capture))["T_world_from_cam"]


@pytest.mark.parametrize("case", sorted(ACCEPTED))
def test_world_accepts(base_capture: Path, base_world: list, tmp_path: Path, capsys: pytest.CaptureFixture,
                       case: str) -> None:
    r = cli(capsys, "world", _broken(base_capture, tmp_path, ACCEPTED[case]), "--json")
    assert r.code == 0 and r.err == "", r.err
    np.testing.assert_allclose(json.loads(r.out)["T_world_from_cam"][2], base_world[2], atol=2e-3)


def test_objects_without_depth_are_reported(base_capture: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """Objects 2 and 3 of mask.png have no depth: grasps lists them as skipped, plan says why it cannot use them."""
    cap = tmp_path / "cap"
    shutil.copytree(base_capture, cap)
    _png(cap / "depth.png", np.where(_arr(cap, "mask.png") > 1, 0, _arr(cap, "depth.png")).astype(np.uint16))
    r = cli(capsys, "grasps", cap, "--json")
    assert r.code == 0, r.err
    res = json.loads(r.out)
    assert [o["id"] for o in res["objects"]] == [1] and res["objects_without_depth"] == [2, 3]
    r = cli(capsys, "plan", cap, "--from", 1, "--to", 2, "--json")
    assert_exit2(r, "depth.png")
    assert "object 2" in r.err


# ---------------------------------------------------------------- score


def _preds(out: Path) -> list[dict]:
    return [{"id": json.loads(ln)["id"], "prediction": json.loads(ln)["answer"]}
            for p in sorted(out.glob("qa/*.jsonl")) for ln in p.read_text().splitlines() if ln]


def _jsonl(rows: list) -> str:
    return "".join(json.dumps(r) + "\n" for r in rows)


PREDICTIONS: dict[str, Callable[[list[dict]], bytes]] = {
    "0-byte file": lambda g: b"",
    "blank lines only": lambda g: b"\n \n\n",
    "ids of another dataset": lambda g: _jsonl([{"id": "other/" + p["id"], "prediction": p["prediction"]}
                                                for p in g]).encode(),
    "UTF-16": lambda g: _jsonl(g).encode("utf-16"),
    "one JSON array": lambda g: json.dumps(g).encode(),
}


@pytest.mark.parametrize("case", sorted(PREDICTIONS))
def test_score_refuses(generated: Path, tmp_path: Path, capsys: pytest.CaptureFixture, case: str) -> None:
    p = tmp_path / "p.jsonl"
    p.write_bytes(PREDICTIONS[case](_preds(generated)))
    ps = tmp_path / "ps.jsonl"
    assert_exit2(cli(capsys, "score", p, "--qa", generated, "--per-sample", ps, "--json"), "p.jsonl")
    assert not ps.exists()


def test_score_counts_what_it_cannot_read(generated: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """A BOM, a line nested too deeply, non-UTF-8 bytes, answers that are not text, a duplicate and huge
    numbers: scored or counted, with no warning on stderr."""
    good = _preds(generated)
    rows = [{"id": good[0]["id"], "prediction": 5}, {"id": good[1]["id"], "prediction": None},
            {"id": good[2]["id"], "prediction": [[1, 2]]}, {"id": good[3]["id"], "prediction": "[(1e300, 1e300)]" * 8}]
    body = b"\xef\xbb\xbf" + _jsonl(good[4:]).encode() + _jsonl(rows).encode() + b"[" * 100000 + b"\n" \
        + b'{"id": "\xff", "prediction": "x"}\n' + _jsonl(good[4:5]).encode()
    p = tmp_path / "p.jsonl"
    p.write_bytes(body)
    r = cli(capsys, "score", p, "--qa", generated, "--json")
    assert r.code == 0 and r.err == "", r.err
    o = json.loads(r.out)["overall"]
    assert (o["n"], o["missing"], o["malformed_lines"], o["unknown_ids"], o["duplicate_ids"]) == \
        (len(good), 0, 1, 1, 1)
    assert o["invalid"] >= 3


def test_score_per_sample_onto_predictions(generated: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    p = tmp_path / "p.jsonl"
    p.write_text(_jsonl(_preds(generated)))
    before = p.read_bytes()
    assert_exit2(cli(capsys, "score", p, "--qa", generated, "--per-sample", p, "--json"), "p.jsonl")
    assert p.read_bytes() == before


# ---------------------------------------------------------------- malformed datasets for score, export, report


def _first(kind: str, fn: Callable[[dict], None]) -> Callable[[Path], None]:
    def edit(o: Path) -> None:
        p = o / "qa" / f"{kind}-00000.jsonl"
        lines = p.read_text().splitlines()
        rec = json.loads(lines[0])
        fn(rec)
        p.write_text("\n".join([json.dumps(rec), *lines[1:]]) + "\n")
    return edit


def _images(o: Path, fn: Callable[[Path], None]) -> None:
    for p in (o / "images").rglob("*.png"):
        fn(p)


DATASET: dict[str, tuple[Callable[[Path], None], str]] = {
    "pose target lacks corners_2d": (_first("pose", lambda r: r["target"].pop("corners_2d")), "pose-00000.jsonl"),
    "pose with 7 corners": (_first("pose", lambda r: r["target"]["corners_2d"].pop()), "pose-00000.jsonl"),
    "pose corners of strings": (_first("pose", lambda r: r["target"].update(corners_2d=[["a", "b"]] * 8)), "pose-00000.jsonl"),
    "spatial label missing": (_first("spatial", lambda r: r["target"].pop("label")), "spatial-00000.jsonl"),
    "depth label a string": (_first("depth", lambda r: r["target"].update(label="yes")), "depth-00000.jsonl"),
    "image_size zero": (_first("pose", lambda r: r.update(image_size=[0, 0])), "pose-00000.jsonl"),
    "image_size null": (_first("pose", lambda r: r.update(image_size=None)), "pose-00000.jsonl"),
    "type unknown": (_first("pose", lambda r: r.update(type="colour")), "pose-00000.jsonl"),
    "type a list": (_first("pose", lambda r: r.update(type=["pose"])), "pose-00000.jsonl"),
    "id a number": (_first("pose", lambda r: r.update(id=5)), "pose-00000.jsonl"),
    "scene_id a string": (_first("pose", lambda r: r.update(scene_id="zero")), "pose-00000.jsonl"),
    "duplicate record ids": (lambda o: (o / "qa" / "pose-00000.jsonl").write_text((o / "qa" / "pose-00000.jsonl").read_text() * 2),
                             "pose-00000.jsonl"),
    "records not UTF-8": (lambda o: (o / "qa" / "pose-00000.jsonl").write_bytes(b'\xff\xfe{"id"\n'), "pose-00000.jsonl"),
    "records nested too deeply": (lambda o: (o / "qa" / "pose-00000.jsonl").write_text("[" * 100000 + "\n"), "pose-00000.jsonl"),
    "record file a folder": (lambda o: ((o / "qa" / "pose-00000.jsonl").unlink(), (o / "qa" / "pose-00000.jsonl").mkdir()),
                             "pose-00000.jsonl"),
}
# Images are read by export and report only.
IMAGES: dict[str, tuple[Callable[[Path], None], str]] = {
    "images of zero bytes": (lambda o: _images(o, lambda p: p.write_bytes(b"")), ".png"),
    "images truncated": (lambda o: _images(o, lambda p: p.write_bytes(p.read_bytes()[:200])), ".png"),
    "images of another size": (lambda o: _images(o, lambda p: _png(p, np.zeros((12, 16, 3), np.uint8))), "16x12"),
    "images 16-bit": (lambda o: _images(o, lambda p: _png(p, np.full((120, 160), 40000, np.uint16))), ".png"),
    "image outside OUT": (_first("pose", lambda r: r.update(image="/etc/hostname")), "hostname"),
}


def _run(command: str, out: Path, tmp: Path, capsys: pytest.CaptureFixture):
    if command == "score":
        p = tmp / "p.jsonl"
        p.write_text(_jsonl([{"id": "x", "prediction": "Yes"}]))
        return cli(capsys, "score", p, "--qa", out, "--per-sample", tmp / "ps.jsonl", "--json")
    if command == "export":
        return cli(capsys, "export", out, "--format", "llava", "--dest", tmp / "exp", "--json")
    return cli(capsys, "report", out, "--json")


@pytest.mark.parametrize(("command", "case"), [(c, k) for c in ("score", "export", "report") for k in sorted(DATASET)]
                         + [(c, k) for c in ("export", "report") for k in sorted(IMAGES)
                            if (c, k) != ("report", "images 16-bit")])  # a report shows them scaled (to_uint8)
def test_dataset_commands_refuse(generated: Path, tmp_path: Path, capsys: pytest.CaptureFixture,
                                 command: str, case: str) -> None:
    out = tmp_path / "out"
    shutil.copytree(generated, out)
    breaker, names = {**DATASET, **IMAGES}[case]
    breaker(out)
    assert_exit2(_run(command, out, tmp_path, capsys), names)
    assert not (tmp_path / "exp").exists() and not (tmp_path / "ps.jsonl").exists()
    assert not (out / "report").exists()
    no_temporaries(out)


def test_report_keeps_previous_report_on_bad_input(generated: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """A report that fails half-way (its last image is truncated) leaves the previous report whole."""
    out = tmp_path / "out"
    shutil.copytree(generated, out)
    assert cli(capsys, "report", out, "--json").code == 0
    before = {p.relative_to(out): p.read_bytes() for p in (out / "report").rglob("*") if p.is_file()}
    last = sorted((out / "images").rglob("*.png"))[-1]
    last.write_bytes(last.read_bytes()[:200])
    assert_exit2(cli(capsys, "report", out, "--json"), last.name)
    assert {p.relative_to(out): p.read_bytes() for p in (out / "report").rglob("*") if p.is_file()} == before
    no_temporaries(out)


@pytest.mark.parametrize("case", ["rgb 16-bit gray", "jpeg named rgb.png"])
def test_ask_places_an_8bit_png(base_capture: Path, tmp_path: Path, capsys: pytest.CaptureFixture, case: str) -> None:
    """`ask --out` writes the image its records name as a real 8-bit PNG, whatever the capture's file was."""
    breakers = {"rgb 16-bit gray": ACCEPTED["rgb 16-bit gray"],
                "jpeg named rgb.png": lambda c: Image.open(c / "rgb.png").save(c / "rgb.png", format="JPEG")}
    cap = _broken(base_capture, tmp_path, breakers[case])
    out = tmp_path / "out"
    r = cli(capsys, "ask", cap, "--out", out)
    assert r.code == 0, r.err
    rel = {json.loads(line)["image"] for f in (out / "qa").glob("*.jsonl") for line in f.read_text().splitlines()}
    assert len(rel) == 1
    with Image.open(out / rel.pop()) as im:
        assert (im.format, im.mode) == ("PNG", "RGB")
