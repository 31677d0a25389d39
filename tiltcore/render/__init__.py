"""Boards and plans as pictures: PNG, SVG, GIF and MP4, from one renderer.

Boards are drawn as the viewer shows them, seen from above: walls dark, open
cells light, the target's cells pink inside a magenta outline, tiles coloured
by glue type with a dark rim, a coloured mark on each edge that has a glue, a
black bar across each bond, a black dot on the fixed seed, and on boards 48
cells wide or more an orange ring around every tile. The configurations come
from the simulator (:mod:`tiltcore.sim`): nothing here knows the rules.

The package is split by concern, each module importing only the ones listed
before it:

- :mod:`.style`: colours, palettes, sizes in cell units, :class:`RenderError`;
- :mod:`.bonds`: positions and bonds of a configuration, from the simulator;
- :mod:`.raster`: the palette-index :class:`Renderer` and PNG pictures;
- :mod:`.svg`: SVG pictures, written as text in cell units;
- :mod:`.plans`: plans replayed into frames, and step ranges;
- :mod:`.gif`: the streaming GIF encoder;
- :mod:`.video`: animations of plans as GIF or MP4 files;
- :mod:`.output`: an image by format name, a file by its suffix;
- :mod:`.notebook`: pictures a notebook shows by itself (:func:`animation`).

Everything public is importable from here, as it was from the single
module this package replaces.
"""

from __future__ import annotations

from .bonds import bond_flags, configuration
from .gif import GifWriter
from .notebook import Animation, animation
from .output import board_image, render_file
from .plans import Plan, check_range, frame_count, plan_of
from .raster import (I_BACKGROUND, I_BOND, I_DONE, I_EDGE, I_FLOOR, I_GRID, I_HALO, I_SEED, I_TARGET_FILL,
                     I_TARGET_LINE, I_TEXT, I_WALL, TRANSPARENT, Renderer, board_png)
from .style import (ANIMATION_WIDTH, BACKGROUND, BOND, DONE, EDGE, FLOOR, GLUE_PALETTE, GRID, HALO, HALO_FROM,
                    IMAGE_WIDTH, MAX_CELL, MIN_CELL, RGB, SEED, TARGET_FILL, TARGET_LINE, TEXT, TILE_PALETTE, WALL,
                    Colours, RenderError, cell_size, palette_color)
from .svg import board_svg
from .video import Progress, animation_bytes, animation_size, write_animation

__all__ = [
    # style
    "RGB", "BACKGROUND", "WALL", "FLOOR", "GRID", "TARGET_FILL", "TARGET_LINE", "BOND", "SEED", "EDGE", "HALO",
    "TEXT", "DONE", "GLUE_PALETTE", "TILE_PALETTE", "HALO_FROM", "IMAGE_WIDTH", "ANIMATION_WIDTH", "MIN_CELL",
    "MAX_CELL", "palette_color", "RenderError", "Colours", "cell_size",
    # bonds
    "bond_flags", "configuration",
    # raster
    "I_BACKGROUND", "I_WALL", "I_FLOOR", "I_GRID", "I_TARGET_FILL", "I_TARGET_LINE", "I_BOND", "I_SEED", "I_EDGE",
    "I_HALO", "I_TEXT", "I_DONE", "TRANSPARENT", "Renderer", "board_png",
    # svg
    "board_svg",
    # plans
    "Plan", "plan_of", "check_range", "frame_count",
    # gif
    "GifWriter",
    # video
    "Progress", "animation_size", "write_animation", "animation_bytes",
    # output
    "board_image", "render_file",
    # notebook
    "Animation", "animation",
]
