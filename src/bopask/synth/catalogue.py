"""The synthetic grocery catalogue as data: one row per object model; obj_id = row index + 1.

Sizes are in millimetres, as BOP models are. `kind` picks the mesh builder (`meshes.py`); `parts`
colours the mesh by height: (z_from_fraction, rgb, part name) bands, from the base up, over the
`color` of the body.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Kind = Literal["box", "can", "bottle", "jar", "bowl"]
RGB = tuple[int, int, int]


@dataclass(frozen=True)
class CatalogueItem:
    """One object model of the catalogue."""

    name: str  # "cereal box"
    kind: Kind
    size_mm: tuple[float, float, float]  # box: x, y, z; revolved: diameter, diameter, height
    color_name: str  # the body's colour in words
    color: RGB
    short: str  # a short noun phrase: "the red cereal box"
    long: str  # a sentence a VLM question can use
    parts: tuple[tuple[float, RGB, str], ...] = ()  # (z fraction where the band starts, colour, part)


CATALOGUE: tuple[CatalogueItem, ...] = (
    CatalogueItem("cereal box", "box", (190.0, 70.0, 280.0), "red", (200, 40, 35), "the red cereal box",
                  "a tall red cardboard box of breakfast cereal"),
    CatalogueItem("crackers box", "box", (160.0, 60.0, 210.0), "orange", (230, 120, 30), "the orange crackers box",
                  "an orange cardboard box of salted crackers"),
    CatalogueItem("tea box", "box", (130.0, 75.0, 65.0), "green", (40, 150, 70), "the green tea box",
                  "a small flat green box of tea bags"),
    CatalogueItem("soup can", "can", (66.0, 66.0, 100.0), "red", (190, 30, 40), "the red soup can",
                  "a red tin can of tomato soup with a white label band",
                  ((0.3, (235, 235, 225), "label"), (0.7, (190, 30, 40), "top"))),
    CatalogueItem("tuna can", "can", (84.0, 84.0, 34.0), "blue", (40, 80, 170), "the blue tuna can",
                  "a short flat blue tin of tuna"),
    CatalogueItem("coffee can", "can", (100.0, 100.0, 140.0), "dark brown", (80, 50, 30), "the brown coffee can",
                  "a large dark brown can of ground coffee with a gold lid",
                  ((0.9, (200, 160, 60), "lid"),)),
    CatalogueItem("ketchup bottle", "bottle", (60.0, 60.0, 190.0), "red", (210, 25, 20),
                  "the red ketchup bottle", "a red plastic squeeze bottle of ketchup with a white cap",
                  ((0.82, (240, 240, 240), "cap"),)),
    CatalogueItem("water bottle", "bottle", (66.0, 66.0, 230.0), "light blue", (120, 180, 230),
                  "the light blue water bottle", "a clear light blue plastic bottle of water with a dark blue cap",
                  ((0.9, (30, 50, 150), "cap"),)),
    CatalogueItem("mustard bottle", "bottle", (70.0, 70.0, 180.0), "yellow", (235, 200, 30),
                  "the yellow mustard bottle", "a yellow plastic bottle of mustard with a yellow cap",
                  ((0.82, (250, 225, 60), "cap"),)),
    CatalogueItem("jam jar", "jar", (70.0, 70.0, 95.0), "purple", (110, 30, 90), "the purple jam jar",
                  "a glass jar of dark purple jam with a gold lid", ((0.82, (210, 170, 60), "lid"),)),
    CatalogueItem("peanut butter jar", "jar", (90.0, 90.0, 110.0), "tan", (190, 140, 80),
                  "the tan peanut butter jar", "a wide plastic jar of peanut butter with a red lid",
                  ((0.84, (200, 30, 30), "lid"),)),
    CatalogueItem("bowl", "bowl", (160.0, 160.0, 55.0), "white", (235, 235, 230), "the white bowl",
                  "a white ceramic bowl, empty, open at the top"),
)

# Colours of the table and of what lies beyond it (RGB).
TABLE_COLOR: RGB = (150, 110, 70)
BACKGROUND_TOP: RGB = (200, 205, 210)
BACKGROUND_BOTTOM: RGB = (120, 125, 135)
