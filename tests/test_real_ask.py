"""Capture labels that are not names, and objects found on tables without a mask.

A labels.json entry that is a placeholder ("single object (not named in source)", "", "object 3") does not
name its object: the questions describe it from the image instead. The mask-free segmentation of real
captures without any mask is checked against objects annotated by hand (tests/data/real_table_objects.json).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from bopask.io.labels import names_object, object_name
from helpers_real import annotated_alone

# What a person reading the question would take for a name, judged by hand.
NAMES = ["red mug", "tomato soup can", "grey toy elephant", "mug 2", "the first object",
         "white cylindrical bottle lying on its side"]
NOT_NAMES = ["single object (not named in source)", "", "   ", "object 3", "the object", "Object", "object #4",
             "unknown item", "Unnamed", "n/a", "None", "TBD", "a nameless box", "no name", "unlabelled object"]


@pytest.mark.parametrize("label", NAMES)
def test_a_name_names_its_object(label: str) -> None:
    assert names_object(label)


@pytest.mark.parametrize("label", NOT_NAMES)
def test_a_placeholder_names_nothing(label: str) -> None:
    assert not names_object(label)
    assert object_name(label) is None


def test_asides_in_parentheses_leave_the_questions() -> None:
    assert object_name("white bowl (source file is named white_mug, but the frame shows a white bowl)") == "white bowl"
    assert object_name("mug (unnamed)") == "mug"
    assert object_name("(no name) object") is None


def test_placeholder_labels_are_described_from_the_image(real_root: Path, tmp_path: Path) -> None:
    """gqcnn's single objects are labelled "single object (not named in source)": the questions name the
    object by a description of what the image shows (size class and colour), never by the placeholder;
    an empty label (copied capture) is the same, and a real name is kept."""
    import shutil

    from bopask.qa.ask import AskConfig, ask

    src = real_root / "gqcnn_primesense" / "single_object_2"
    recs = ask(AskConfig(src))
    assert recs and all("not named" not in r["question"] and "single object" not in r["question"] for r in recs)
    described = re.compile(r"(small|medium-sized|large) (%s) object" % "|".join(COLOURS))
    assert all(described.search(r["question"]) for r in recs), [r["question"] for r in recs]
    cap = tmp_path / src.name  # the folder's name seeds the wording
    shutil.copytree(src, cap)
    (cap / "labels.json").write_text(json.dumps({"1": ""}))
    assert [r["question"] for r in ask(AskConfig(cap))] == [r["question"] for r in recs]
    (cap / "labels.json").write_text(json.dumps({"1": "orange bottle (a sample)"}))
    assert all("the orange bottle" in r["question"] and "sample" not in r["question"] for r in ask(AskConfig(cap)))


@pytest.mark.slow
# 000005: the grown-region rule that found its coffee table (9219a16) took the wrong plane on the HD shelf
# capture without mask (test_world_realistic_hd, 350 mm off); reverted until a rule holds for both.
@pytest.mark.parametrize("frame", [pytest.param("ucn_demo/000005", marks=pytest.mark.xfail(
    strict=True, reason="the floor is taken for the coffee table (grown-region rule reverted)")), "ucn_demo/000006"])
def test_segmentation_finds_hand_annotated_objects(real_root: Path, frame: str) -> None:
    """Without a mask, on the low coffee table seen from above: each object annotated by hand is found as an
    instance of its own (it holds no other annotated object): all 3 on 000005 (none before: the floor,
    half a metre under the table, was taken for the support), 6 of 12 on 000006 (a stack of a box, a tin and
    an eraser is one instance; a lying marker is too thin or joins the box it touches)."""
    from bopask.io.capture import load_capture
    from bopask.world.unmasked import segment_capture

    want = {"ucn_demo/000005": 3, "ucn_demo/000006": 6}[frame]
    alone = annotated_alone(frame, segment_capture(load_capture(real_root / frame)).instance_mask)
    assert alone is not None and sum(alone.values()) >= want, alone


COLOURS = ("red", "orange", "yellow", "green", "blue", "purple", "pink", "brown", "white", "grey", "black")


def _core_colour(folder: Path, iid: int) -> str:
    from scipy import ndimage

    from bopask.io.capture import load_capture
    from bopask.perception.appearance import colour_name

    cap = load_capture(folder)
    return colour_name(cap.rgb[ndimage.binary_erosion(cap.instance_mask == iid, iterations=2)])


def test_colour_names_match_the_labels_and_the_eye(real_root: Path) -> None:
    """The colour word of an unnamed object's description, read on its mask: the colour word of its label where
    labels.json has one colour word (GraspNet's and the 6-DOF demo's objects; measured 8 of 10: the dark navy
    mug reads black, the teal "green" bowl blue), and the colour judged by hand on gqcnn's objects, whose board casts a
    green tint over black ones (4 of 4; before, 1: black objects read green)."""
    agree, total = 0, 0
    for src in ("graspnet1b_kinect", "sixdof_graspnet_demo"):
        for folder in sorted(p.parent for p in (real_root / src).glob("*/labels.json")):
            labels = json.loads((folder / "labels.json").read_text())
            for k, text in labels.items():
                said = [c for c in COLOURS if c in text.split()]
                if len(said) == 1 and "(" not in text:  # not the white_mug frame's note on its bowl
                    total += 1
                    agree += _core_colour(folder, int(k)) == said[0]
    assert total == 10 and agree >= 8, (agree, total)
    judged = {k: v for k, v in json.loads((Path(__file__).parent / "data" / "real_object_colours.json").read_text()
                                          ).items() if not k.startswith("_")}
    wrong = {k: _core_colour(real_root / k, 1) for k, ok in judged.items() if _core_colour(real_root / k, 1) not in ok}
    assert not wrong, wrong


@pytest.mark.slow
def test_grasp_questions_on_the_single_objects(real_root: Path) -> None:
    """The 6-DOF GraspNet demo's objects are grasped by a Franka hand in their source: `ask` asks a grasp
    question on 2 of its 6 captures (1 before: a side grasp of the mug lifted back from its whole-pixel
    points 5.1 mm off, within the 6 mm voxels of the cloud it is lifted onto but not the 5 mm a mesh gets),
    and each question's grasp lies on its object: the tips' midpoint (the grasp origin, between the
    contacts) projects inside the object's mask (dilated 3 px)."""
    import numpy as np
    from scipy import ndimage

    from bopask.io.capture import load_capture
    from bopask.qa.ask import AskConfig, ask

    asked = 0
    for folder in sorted(p.parent for p in (real_root / "sixdof_graspnet_demo").glob("*/mask.png")):
        mask = ndimage.binary_dilation(load_capture(folder).instance_mask == 1, iterations=3)
        grasps = [r for r in ask(AskConfig(folder)) if r["type"] == "grasp"]
        asked += bool(grasps)
        for r in grasps:
            p = r["target"]["points_2d"]
            u, v = np.rint((np.array(p["left_tip"]) + np.array(p["right_tip"])) / 2).astype(int)
            assert mask[v, u], (folder.name, p)
    assert asked >= 2
