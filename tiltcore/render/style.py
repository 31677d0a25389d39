"""The look of a board, shared by the raster and the SVG renderer.

Colours (the viewer's), the glue and tile palettes, the sizes of the parts
of a tile in cell units, the default picture widths, which colour each tile
kind and glue label gets (:class:`Colours`), and the error every renderer
raises. It sits at the bottom of the package so that every drawing module
takes its colours and sizes from one place and pictures, SVG and the viewer
agree.
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass

import numpy as np

from ..model import Instance

# -- colours (the viewer's) ------------------------------------------------------------

RGB = tuple[int, int, int]

BACKGROUND: RGB = (255, 255, 255)
WALL: RGB = (52, 58, 68)
FLOOR: RGB = (247, 246, 240)
GRID: RGB = (221, 221, 214)
TARGET_FILL: RGB = (250, 222, 236)
TARGET_LINE: RGB = (214, 0, 110)
BOND: RGB = (28, 28, 28)
SEED: RGB = (18, 18, 18)
EDGE: RGB = (70, 74, 82)
HALO: RGB = (235, 120, 30)
TEXT: RGB = (28, 28, 28)
DONE: RGB = (0, 128, 64)

#: Saturated colours for glue labels (the marks on tile edges).
GLUE_PALETTE: list[RGB] = [
    (230, 25, 75), (0, 130, 200), (60, 180, 75), (245, 130, 48), (145, 30, 180),
    (0, 170, 170), (240, 50, 230), (150, 110, 40), (128, 128, 0), (0, 0, 128),
]
#: Softer colours for tiles, one per glue type.
TILE_PALETTE: list[RGB] = [
    (255, 214, 102), (128, 200, 230), (170, 220, 130), (250, 160, 150), (196, 170, 230),
    (120, 215, 200), (250, 190, 120), (230, 170, 210), (210, 210, 120), (150, 175, 230),
]

#: Boards at least this many cells wide (or high) get a ring around every tile.
HALO_FROM = 48
#: Default picture width in pixels for images and for animations.
IMAGE_WIDTH = 800
ANIMATION_WIDTH = 640
#: Cell sizes in pixels that a width is rounded into.
MIN_CELL, MAX_CELL = 2, 64

# Geometry in cell units (a cell is 1 x 1), as the viewer draws it.
_RIM = 0.96        # the dark rim under a tile
_BODY = 0.86       # the tile's coloured top
_MARK_AT = 0.32    # a glue mark's distance from the tile centre
_MARK_LONG, _MARK_SHORT = 0.56, 0.12
_BOND_LONG, _BOND_SHORT = 0.36, 0.20
_SEED_R = 0.17
_HALO_IN, _HALO_OUT = 1.3, 2.1
_LINE = 0.09       # the target outline


def palette_color(palette: list[RGB], i: int) -> RGB:
    """The ``i``-th colour: the palette first, then evenly spread hues (as the viewer)."""
    if i < len(palette):
        return palette[i]
    h = (i * 0.618033988749895) % 1.0
    r, g, b = colorsys.hsv_to_rgb(h, 0.45, 0.95)
    return (int(r * 255), int(g * 255), int(b * 255))


def _hex(rgb: RGB) -> str:
    return "#%02x%02x%02x" % tuple(rgb)


class RenderError(ValueError):
    """A rendering request that cannot be met; names the parameter and the problem."""

    def __init__(self, field: str, problem: str):
        super().__init__(f"{field}: {problem}")
        self.field = field
        self.problem = problem


@dataclass(frozen=True)
class Colours:
    """Which colour each tile and each glue label gets (shared by raster and SVG)."""

    kinds: list[tuple]           # distinct glue 4-tuples, in tile order
    kind_of: np.ndarray          # (n,) index into kinds per tile
    glue_labels: list[str]       # sorted
    kind_rgb: list[RGB]
    glue_rgb: dict[str, RGB]

    @classmethod
    def of(cls, instance: Instance) -> "Colours":
        kinds = list(dict.fromkeys(t.glues for t in instance.tiles))
        index = {k: i for i, k in enumerate(kinds)}
        labels = sorted({g for t in instance.tiles for g in t.glues if g is not None})
        return cls(
            kinds, np.array([index[t.glues] for t in instance.tiles], dtype=np.int64), labels,
            [palette_color(TILE_PALETTE, i) for i in range(len(kinds))],
            {g: palette_color(GLUE_PALETTE, i) for i, g in enumerate(labels)},
        )


def cell_size(instance: Instance, width: int | None = None, default: int = IMAGE_WIDTH) -> int:
    """Pixels per cell for a picture about ``width`` pixels wide (the largest whole size that fits)."""
    w = default if width is None else int(width)
    if w < 1:
        raise RenderError("width", f"{w} must be a positive number of pixels")
    side = max(instance.board.width, instance.board.height)
    return int(max(MIN_CELL, min(MAX_CELL, w // side)))
