"""Boards and plans as pictures: PNG, SVG, GIF and MP4, from one renderer.

Boards are drawn as the viewer shows them, seen from above: walls dark, open
cells light, the target's cells pink inside a magenta outline, tiles coloured
by glue type with a dark rim, a coloured mark on each edge that has a glue, a
black bar across each bond, a black dot on the fixed seed, and on boards 48
cells wide or more an orange ring around every tile.

Raster pictures are arrays of palette indices (one byte a pixel, one palette
for everything). The board (walls, floor, target) is drawn once; each frame
copies it and writes the tiles, rings and bonds with one fancy-indexed
assignment each, and the caption from cached glyphs, so a frame costs about
the same on a 120x120 board as on a small one. GIF frames are streamed to
the file as the changed rectangle only (Pillow's LZW encoder); MP4 goes
through the ffmpeg binary that imageio-ffmpeg ships. The configurations
come from the simulator (:mod:`tiltcore.sim`): nothing here knows the rules.

SVG is written as text in cell units: one rectangle per run of wall cells in
a row, one per target cell, and one group (``<g class="tile">``) per tile.
"""

from __future__ import annotations

import colorsys
import io
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, Callable, Iterator, Sequence
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from .model import Instance
from .moves import Move, expand, to_string
from .sim import Frame, Simulator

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


# -- bonds ---------------------------------------------------------------------------------


def bond_flags(instance: Instance, xy: Sequence[tuple[int, int]], polyominoes: Sequence[Sequence[int]]) -> tuple[np.ndarray, np.ndarray]:
    """Which tiles are bonded to their east and to their south neighbour.

    Two adjacent tiles of one polyomino whose facing glues stick are bonded
    (bonds never break, and positions alone decide them).

    Returns
    -------
    east, south : ndarray of bool, shape (n,)
    """
    n = len(xy)
    east = np.zeros(n, dtype=bool)
    south = np.zeros(n, dtype=bool)
    if n < 2:
        return east, south
    group = np.full(n, -1, dtype=np.int64)
    for g, members in enumerate(polyominoes):
        if len(members) > 1:
            group[list(members)] = g
    if (group < 0).all():
        return east, south
    at = {tuple(c): i for i, c in enumerate(xy)}
    rules, tiles = instance.glue_rules, instance.tiles
    for i, (x, y) in enumerate(xy):
        if group[i] < 0:
            continue
        for out, (dx, dy), edge, facing in ((east, (1, 0), 1, 3), (south, (0, 1), 2, 0)):
            j = at.get((x + dx, y + dy))
            if j is not None and group[j] == group[i] and rules.sticks(tiles[i].glues[edge], tiles[j].glues[facing]):
                out[i] = True
    return east, south


# -- the raster renderer ---------------------------------------------------------------------

# Fixed palette slots; tile kinds and glue labels follow.
_FIXED = [BACKGROUND, WALL, FLOOR, GRID, TARGET_FILL, TARGET_LINE, BOND, SEED, EDGE, HALO]
(I_BACKGROUND, I_WALL, I_FLOOR, I_GRID, I_TARGET_FILL, I_TARGET_LINE, I_BOND, I_SEED, I_EDGE, I_HALO) = range(len(_FIXED))
_LEVELS = 4  # shades of text, for smooth glyph edges
I_TEXT = len(_FIXED)
I_DONE = I_TEXT + _LEVELS
_FIRST_FREE = I_DONE + _LEVELS
#: Never a colour: in GIF frames after the first it marks pixels left as they were.
TRANSPARENT = 255


def _blend(a: RGB, b: RGB, t: float) -> RGB:
    return tuple(int(round(a[k] + (b[k] - a[k]) * t)) for k in range(3))  # type: ignore[return-value]


def _centres(p: int, lo: float, hi: float) -> np.ndarray:
    """Pixel centres, in cell units, of pixels ``lo*p .. hi*p``."""
    return (np.arange(int(np.floor(lo * p)), int(np.ceil(hi * p))) + 0.5) / p


def _rect(p: int, cx: float, cy: float, w: float, h: float, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Pixels whose centres lie in the rectangle (at least one pixel thick either way)."""
    hw, hh = max(w / 2, 0.5 / p), max(h / 2, 0.5 / p)
    return (np.abs(u - cx) <= hw + 1e-9) & (np.abs(v - cy) <= hh + 1e-9)


class Renderer:
    """Draws configurations of one instance as palette-index arrays.

    Parameters
    ----------
    instance
        The board, tiles, glue rules and target to draw.
    width
        Picture width in pixels, about (the cell size is the largest whole
        number of pixels that fits, between 2 and 64); default 800.
    cell
        Pixels per cell, instead of ``width``.
    caption
        Leave a band above the board for a caption (the step counter).
    halo
        Ring every tile; default: on boards 48 cells wide or more.
    """

    def __init__(self, instance: Instance, width: int | None = None, cell: int | None = None,
                 caption: bool = False, halo: bool | None = None):
        self.instance = instance
        b = instance.board
        p = int(cell) if cell is not None else cell_size(instance, width)
        if not MIN_CELL <= p <= MAX_CELL:
            raise RenderError("cell", f"{p} pixels per cell; between {MIN_CELL} and {MAX_CELL}")
        self.cell = p
        self.n = len(instance.tiles)
        self.colours = Colours.of(instance)
        self.halo = max(b.width, b.height) >= HALO_FROM if halo is None else bool(halo)
        self._font = None
        self._glyphs: dict[tuple[str, int], tuple[np.ndarray, int]] = {}
        self.band = self._band_height() if caption else 0
        self.board_px = (b.width * p, b.height * p)
        self.width = self.board_px[0]
        self.height = self.band + self.board_px[1]
        self.palette = self._palette()
        self._static = self._draw_board()
        self._sprites()

    # -- layout -------------------------------------------------------------------------
    def origin(self, x: float, y: float) -> tuple[int, int]:
        """Pixel (column, row) of the top-left corner of cell ``(x, y)`` in the picture."""
        return int(round(x * self.cell)), self.band + int(round(y * self.cell))

    def center(self, x: int, y: int) -> tuple[int, int]:
        """Pixel (column, row) at the centre of cell ``(x, y)``."""
        c, r = self.origin(x, y)
        return c + self.cell // 2, r + self.cell // 2

    # -- palette --------------------------------------------------------------------------
    def _palette(self) -> np.ndarray:
        c = self.colours
        colours = list(_FIXED)
        colours += [_blend(BACKGROUND, TEXT, (k + 1) / _LEVELS) for k in range(_LEVELS)]
        colours += [_blend(BACKGROUND, DONE, (k + 1) / _LEVELS) for k in range(_LEVELS)]
        free = TRANSPARENT - _FIRST_FREE  # the last slot stays free: GIF frames mark unchanged pixels with it
        kinds = c.kind_rgb[: free // 2] if len(c.kind_rgb) + len(c.glue_labels) > free else c.kind_rgb
        self._kind_slots = len(kinds)
        colours += kinds
        glues = [c.glue_rgb[g] for g in c.glue_labels][: TRANSPARENT - len(colours)]
        self._glue_first = _FIRST_FREE + self._kind_slots
        self._glue_slots = max(1, len(glues))
        colours += glues
        pal = np.zeros((256, 3), dtype=np.uint8)
        pal[: len(colours)] = np.array(colours, dtype=np.uint8)
        return pal

    def _kind_index(self, k: int) -> int:
        return _FIRST_FREE + k % max(1, self._kind_slots)

    def _glue_index(self, label: str) -> int:
        return self._glue_first + self.colours.glue_labels.index(label) % self._glue_slots

    # -- the static board --------------------------------------------------------------------
    def _draw_board(self) -> np.ndarray:
        inst, p = self.instance, self.cell
        b = inst.board
        cells = np.full((b.height, b.width), I_FLOOR, dtype=np.uint8)
        for x, y in inst.target:
            cells[y, x] = I_TARGET_FILL
        cells[b.blocked] = I_WALL
        board = np.repeat(np.repeat(cells, p, axis=0), p, axis=1)
        if max(b.width, b.height) <= 64 and p >= 8:  # grid lines between open cells
            open_px = np.repeat(np.repeat(~b.blocked, p, axis=0), p, axis=1)
            line = np.zeros(board.shape, dtype=bool)
            for k in range(max(1, p // 24)):
                line[k::p, :] = True
                line[:, k::p] = True
            board[line & open_px] = I_GRID
        t = max(1, int(round(_LINE * p)))
        lo, hi = t // 2, t - t // 2
        target = inst.target_set
        H, W = board.shape
        for x, y in target:
            x0, y0 = x * p, y * p
            if (x, y - 1) not in target:
                board[max(0, y0 - lo): y0 + hi, max(0, x0 - lo): x0 + p + hi] = I_TARGET_LINE
            if (x, y + 1) not in target:
                board[max(0, y0 + p - lo): min(H, y0 + p + hi), max(0, x0 - lo): x0 + p + hi] = I_TARGET_LINE
            if (x - 1, y) not in target:
                board[max(0, y0 - lo): y0 + p + hi, max(0, x0 - lo): x0 + hi] = I_TARGET_LINE
            if (x + 1, y) not in target:
                board[max(0, y0 - lo): y0 + p + hi, max(0, x0 + p - lo): min(W, x0 + p + hi)] = I_TARGET_LINE
        out = np.full((self.height, self.width), I_BACKGROUND, dtype=np.uint8)
        out[self.band:] = board
        return out

    # -- sprites -----------------------------------------------------------------------------
    def _sprites(self) -> None:
        """Pixel offsets and values of every tile, ring and bond bar, relative to the tile's corner."""
        p, W = self.cell, self.width
        u = _centres(p, 0, 1)[None, :]
        v = _centres(p, 0, 1)[:, None]
        rim = _rect(p, 0.5, 0.5, _RIM, _RIM, u, v)
        body = _rect(p, 0.5, 0.5, _BODY, _BODY, u, v)
        marks = [
            _rect(p, 0.5, 0.5 - _MARK_AT, _MARK_LONG, _MARK_SHORT, u, v),  # N (up on screen)
            _rect(p, 0.5 + _MARK_AT, 0.5, _MARK_SHORT, _MARK_LONG, u, v),  # E
            _rect(p, 0.5, 0.5 + _MARK_AT, _MARK_LONG, _MARK_SHORT, u, v),  # S
            _rect(p, 0.5 - _MARK_AT, 0.5, _MARK_SHORT, _MARK_LONG, u, v),  # W
        ]
        seed = (u - 0.5) ** 2 + (v - 0.5) ** 2 <= max(_SEED_R, 0.5 / p) ** 2
        rr, cc = np.nonzero(rim)
        self._tile_rc = (rr, cc)
        self._tile_off = rr * W + cc
        vals = np.empty((self.n, len(rr)), dtype=np.uint8)
        sprite_of_kind: dict[tuple, np.ndarray] = {}
        for i, t in enumerate(self.instance.tiles):
            key = (t.glues, t.fixed)
            if key not in sprite_of_kind:
                img = np.full((p, p), I_EDGE, dtype=np.uint8)
                img[body] = self._kind_index(int(self.colours.kind_of[i]))
                for e, g in enumerate(t.glues):
                    if g is not None:
                        img[marks[e]] = self._glue_index(g)
                if t.fixed:
                    img[seed] = I_SEED
                sprite_of_kind[key] = img[rr, cc]
            vals[i] = sprite_of_kind[key]
        self._tile_vals = vals
        # A ring around the tile centre (drawn under the tiles, clipped to the board).
        if self.halo:
            hu = _centres(p, -_HALO_OUT + 0.5, _HALO_OUT + 0.5)
            d2 = (hu[None, :] - 0.5) ** 2 + (hu[:, None] - 0.5) ** 2
            hr, hc = np.nonzero((d2 >= _HALO_IN ** 2) & (d2 <= _HALO_OUT ** 2))
            first = int(np.floor((-_HALO_OUT + 0.5) * p))
            self._halo_rc = (hr + first, hc + first)
        # Bond bars across the tile's east and south borders.
        wu = _centres(p, 0, 2)[None, :]
        wv = _centres(p, 0, 1)[:, None]
        er, ec = np.nonzero(_rect(p, 1.0, 0.5, _BOND_LONG, _BOND_SHORT, wu, wv))
        self._east_off = er * W + ec
        su = _centres(p, 0, 1)[None, :]
        sv = _centres(p, 0, 2)[:, None]
        sr, sc = np.nonzero(_rect(p, 0.5, 1.0, _BOND_SHORT, _BOND_LONG, su, sv))
        self._south_off = sr * W + sc

    # -- text ------------------------------------------------------------------------------------
    def _font_size(self) -> int:
        return int(max(11, min(24, round(self.cell * self.instance.board.width / 30))))

    def _load_font(self):
        if self._font is None:
            from PIL import ImageFont

            try:
                self._font = ImageFont.load_default(self._font_size())
            except TypeError:  # an old Pillow without sizes
                self._font = ImageFont.load_default()
        return self._font

    def _band_height(self) -> int:
        font = self._load_font()
        try:
            ascent, descent = font.getmetrics()
        except AttributeError:
            ascent, descent = 11, 3
        self._ascent = ascent
        self._margin = max(2, self._font_size() // 4)
        return ascent + descent + 2 * self._margin

    def _glyph(self, ch: str, base: int) -> tuple[np.ndarray, int]:
        key = (ch, base)
        got = self._glyphs.get(key)
        if got is None:
            from PIL import Image, ImageDraw

            font = self._load_font()
            adv = max(1, int(round(font.getlength(ch)))) if hasattr(font, "getlength") else 7
            img = Image.new("L", (adv + 2, self.band), 0)
            try:
                ImageDraw.Draw(img).text((0, self._margin + self._ascent), ch, fill=255, font=font, anchor="ls")
            except (ValueError, TypeError):  # a bitmap font: no anchors
                ImageDraw.Draw(img).text((0, self._margin), ch, fill=255, font=font)
            alpha = np.asarray(img, dtype=np.float32) / 255.0
            levels = np.rint(alpha * _LEVELS).astype(np.int16)  # 0 = nothing, 1.._LEVELS = shades
            glyph = np.where(levels > 0, base + levels - 1, -1).astype(np.int16)
            got = (glyph, adv)
            self._glyphs[key] = got
        return got

    def _write(self, canvas: np.ndarray, text: str, x: int, base: int = I_TEXT) -> int:
        for ch in text:
            glyph, adv = self._glyph(ch, base)
            h, w = glyph.shape
            w = min(w, self.width - x)
            if w <= 0:
                break
            region = canvas[: h, x: x + w]
            g = glyph[:, :w]
            m = g >= 0
            region[m] = g[m]
            x += adv
        return x

    def caption_width(self, text: str) -> int:
        """Pixels the caption ``text`` takes."""
        return sum(self._glyph(ch, I_TEXT)[1] for ch in text)

    # -- frames ------------------------------------------------------------------------------------
    def draw(self, xy: np.ndarray, east: np.ndarray | None = None, south: np.ndarray | None = None,
             caption: str | None = None, note: str | None = None, out: np.ndarray | None = None) -> np.ndarray:
        """One picture as palette indices, shape (height, width).

        Parameters
        ----------
        xy
            Tile positions (n, 2) in cells, in the instance's tile order;
            fractions place tiles between cells (smooth motion).
        east, south
            Bonds to the east and south neighbour per tile (see
            :func:`bond_flags`); none if omitted.
        caption, note
            Text for the band above the board (needs ``caption=True``);
            ``note`` follows in green (say, "assembled").
        out
            An array to draw into instead of a new one.
        """
        canvas = out if out is not None else np.empty_like(self._static)
        np.copyto(canvas, self._static)
        if self.n:
            xy = np.asarray(xy, dtype=np.float64).reshape(self.n, 2)
            px = np.rint(xy * self.cell).astype(np.int64)
            col, row = px[:, 0], px[:, 1] + self.band
            flat = canvas.reshape(-1)
            if self.halo:
                hr = row[:, None] + self._halo_rc[0][None, :]
                hc = col[:, None] + self._halo_rc[1][None, :]
                ok = (hr >= self.band) & (hr < self.height) & (hc >= 0) & (hc < self.width)
                flat[hr[ok] * self.width + hc[ok]] = I_HALO
            corner = row * self.width + col
            flat[corner[:, None] + self._tile_off[None, :]] = self._tile_vals
            if east is not None and east.any():
                flat[(corner[east][:, None] + self._east_off[None, :]).ravel()] = I_BOND
            if south is not None and south.any():
                flat[(corner[south][:, None] + self._south_off[None, :]).ravel()] = I_BOND
        if self.band and (caption or note):
            x = self._margin
            if caption:
                x = self._write(canvas, caption, x)
            if note:
                self._write(canvas, ("  " if caption else "") + note, x, I_DONE)
        return canvas

    def rgb(self, picture: np.ndarray) -> np.ndarray:
        """Palette indices to an RGB array (height, width, 3)."""
        return self.palette[picture]

    def image(self, picture: np.ndarray):
        """Palette indices to a Pillow image in mode P."""
        from PIL import Image

        h, w = picture.shape
        im = Image.frombytes("P", (w, h), np.ascontiguousarray(picture, dtype=np.uint8).tobytes())
        im.putpalette(self.palette.tobytes())
        return im


# -- configurations ----------------------------------------------------------------------------


def _positions(instance: Instance, xy: Sequence[Sequence[int]] | None) -> Instance:
    if xy is None:
        return instance
    return instance.with_positions([tuple(int(v) for v in c) for c in xy])


def configuration(instance: Instance, xy: Sequence[Sequence[int]] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, Frame]:
    """Positions, bonds and the frame of one configuration (the instance's own if ``xy`` is None)."""
    sim = Simulator(_positions(instance, xy))
    f = sim.frame(True)
    east, south = bond_flags(instance, f.xy, f.polyominoes)
    return np.array(f.xy, dtype=np.int64).reshape(-1, 2), east, south, f


def board_png(instance: Instance, xy: Sequence[Sequence[int]] | None = None, width: int | None = None,
              caption: str | None = None) -> bytes:
    """A configuration as PNG bytes (the board's own start if ``xy`` is None).

    Parameters
    ----------
    instance
        The board to draw.
    xy
        Tile positions ``[x, y]`` in tile order; bonds follow from them.
    width
        Picture width in pixels, about (default 800).
    caption
        A line of text above the board.
    """
    pos, east, south, _ = configuration(instance, xy)
    r = Renderer(instance, width=width, caption=bool(caption))
    buf = io.BytesIO()
    r.image(r.draw(pos, east, south, caption=caption)).save(buf, format="PNG", optimize=False, compress_level=6)
    return buf.getvalue()


def board_svg(instance: Instance, xy: Sequence[Sequence[int]] | None = None, width: int | None = None) -> str:
    """A configuration as an SVG document (vector, in cell units; for papers).

    One ``rect`` per run of wall cells in a row and per target cell, one
    ``<g class="tile">`` per tile (rim, top, glue marks, seed dot), one
    ``rect`` per bond. ``width`` sets the nominal size in pixels (default 800).
    """
    pos, east, south, _ = configuration(instance, xy)
    b = instance.board
    p = cell_size(instance, width)
    col = Colours.of(instance)
    out: list[str] = []
    w = out.append
    name = instance.name or "tilt board"
    w('<?xml version="1.0" encoding="UTF-8"?>\n')
    w(f'<svg xmlns="http://www.w3.org/2000/svg" version="1.1" viewBox="0 0 {b.width} {b.height}" '
      f'width="{b.width * p}" height="{b.height * p}" shape-rendering="crispEdges">\n')
    w(f"<title>{escape(name)}</title>\n")
    w(f'<rect class="floor" x="0" y="0" width="{b.width}" height="{b.height}" fill="{_hex(FLOOR)}"/>\n')
    w(f'<g class="target" fill="{_hex(TARGET_FILL)}">\n')
    for x, y in sorted(instance.target, key=lambda c: (c[1], c[0])):
        w(f'<rect x="{x}" y="{y}" width="1" height="1"/>\n')
    w("</g>\n")
    if max(b.width, b.height) <= 64:
        d = " ".join(f"M{x} 0V{b.height}" for x in range(1, b.width)) + " " + " ".join(f"M0 {y}H{b.width}" for y in range(1, b.height))
        w(f'<path class="grid" d="{d.strip()}" stroke="{_hex(GRID)}" stroke-width="0.03" fill="none"/>\n')
    w(f'<g class="walls" fill="{_hex(WALL)}">\n')
    for y in range(b.height):
        row = b.blocked[y]
        x = 0
        while x < b.width:
            if row[x]:
                x0 = x
                while x < b.width and row[x]:
                    x += 1
                w(f'<rect x="{x0}" y="{y}" width="{x - x0}" height="1"/>\n')
            else:
                x += 1
    w("</g>\n")
    target = instance.target_set
    segs = []
    for x, y in sorted(target):
        if (x, y - 1) not in target:
            segs.append(f"M{x} {y}H{x + 1}")
        if (x, y + 1) not in target:
            segs.append(f"M{x} {y + 1}H{x + 1}")
        if (x - 1, y) not in target:
            segs.append(f"M{x} {y}V{y + 1}")
        if (x + 1, y) not in target:
            segs.append(f"M{x + 1} {y}V{y + 1}")
    if segs:
        w(f'<path class="target-outline" d="{" ".join(segs)}" stroke="{_hex(TARGET_LINE)}" stroke-width="{_LINE}" '
          'fill="none" stroke-linecap="square"/>\n')
    halo = max(b.width, b.height) >= HALO_FROM
    if halo and len(pos):
        r, sw = (_HALO_IN + _HALO_OUT) / 2, _HALO_OUT - _HALO_IN
        w(f'<g class="halos" fill="none" stroke="{_hex(HALO)}" stroke-width="{sw:g}">\n')
        for x, y in pos:
            w(f'<circle cx="{x + 0.5:g}" cy="{y + 0.5:g}" r="{r:g}"/>\n')
        w("</g>\n")
    w('<g class="tiles">\n')
    rim0, body0 = (1 - _RIM) / 2, (1 - _BODY) / 2
    marks = [
        (0.5 - _MARK_LONG / 2, 0.5 - _MARK_AT - _MARK_SHORT / 2, _MARK_LONG, _MARK_SHORT),
        (0.5 + _MARK_AT - _MARK_SHORT / 2, 0.5 - _MARK_LONG / 2, _MARK_SHORT, _MARK_LONG),
        (0.5 - _MARK_LONG / 2, 0.5 + _MARK_AT - _MARK_SHORT / 2, _MARK_LONG, _MARK_SHORT),
        (0.5 - _MARK_AT - _MARK_SHORT / 2, 0.5 - _MARK_LONG / 2, _MARK_SHORT, _MARK_LONG),
    ]
    for i, (t, (x, y)) in enumerate(zip(instance.tiles, pos)):
        glues = ",".join(g if g is not None else "-" for g in t.glues)
        w(f'<g class="tile{" seed" if t.fixed else ""}" id="tile-{i}" data-glues={quoteattr(glues)} '
          f'transform="translate({x} {y})">\n')
        w(f'<rect x="{rim0:g}" y="{rim0:g}" width="{_RIM:g}" height="{_RIM:g}" fill="{_hex(EDGE)}"/>\n')
        w(f'<rect x="{body0:g}" y="{body0:g}" width="{_BODY:g}" height="{_BODY:g}" '
          f'fill="{_hex(col.kind_rgb[int(col.kind_of[i])])}"/>\n')
        for e, g in enumerate(t.glues):
            if g is not None:
                mx, my, mw, mh = marks[e]
                w(f'<rect class="glue" x="{mx:g}" y="{my:g}" width="{mw:g}" height="{mh:g}" fill="{_hex(col.glue_rgb[g])}"/>\n')
        if t.fixed:
            w(f'<circle cx="0.5" cy="0.5" r="{_SEED_R:g}" fill="{_hex(SEED)}"/>\n')
        w("</g>\n")
    w("</g>\n")
    w(f'<g class="bonds" fill="{_hex(BOND)}">\n')
    for i, (x, y) in enumerate(pos):
        if east[i]:
            w(f'<rect x="{x + 1 - _BOND_LONG / 2:g}" y="{y + 0.5 - _BOND_SHORT / 2:g}" width="{_BOND_LONG:g}" height="{_BOND_SHORT:g}"/>\n')
        if south[i]:
            w(f'<rect x="{x + 0.5 - _BOND_SHORT / 2:g}" y="{y + 1 - _BOND_LONG / 2:g}" width="{_BOND_SHORT:g}" height="{_BOND_LONG:g}"/>\n')
    w("</g>\n</svg>\n")
    return "".join(out)


def board_image(instance: Instance, format: str = "png", xy: Sequence[Sequence[int]] | None = None,
                width: int | None = None) -> bytes:
    """A configuration as ``png`` or ``svg`` bytes (for the API and the viewer's export buttons)."""
    if format == "png":
        return board_png(instance, xy, width)
    if format == "svg":
        return board_svg(instance, xy, width).encode()
    raise RenderError("format", f"{format!r}: images are png or svg")


# -- plans ---------------------------------------------------------------------------------------


@dataclass
class Plan:
    """The configurations of a plan: ``frames[k]`` after ``moves[k - 1]`` (``frames[0]`` the start)."""

    moves: list[Move]
    frames: list[Frame]

    @property
    def length(self) -> int:
        return len(self.moves)


def plan_of(instance: Instance, moves: str | Sequence[Move], full_tilt: bool = False,
            end: int | None = None) -> Plan:
    """Replay a move string or script with the simulator; configurations up to step ``end``.

    ``full_tilt`` makes every move a full tilt. Moves past ``end`` are kept
    (for the step counter) but not played.
    """
    steps = expand(moves) if isinstance(moves, str) else list(moves)
    last = len(steps) if end is None else max(0, min(int(end), len(steps)))
    sim = Simulator(instance)
    frames = [sim.frame(True)]
    for d, t in steps[:last]:
        moved = sim.tilt(d) if (t or full_tilt) else sim.step(d)
        frames.append(sim.frame(moved))
    if full_tilt:
        steps = [(d, True) for d, _ in steps]
    return Plan(steps, frames)


def check_range(length: int, start: int | None, end: int | None) -> tuple[int, int]:
    """The steps ``start..end`` of a plan of ``length`` moves, checked (defaults: all)."""
    s = 0 if start is None else int(start)
    e = length if end is None else int(end)
    if s < 0:
        raise RenderError("start", f"{s} must be at least 0")
    if e < 0:
        raise RenderError("end", f"{e} must be at least 0")
    if s > length:
        raise RenderError("start", f"{s} is past the plan's last step ({length})")
    if e > length:
        raise RenderError("end", f"{e} is past the plan's last step ({length})")
    if s > e:
        raise RenderError("start", f"{s} comes after end {e}")
    return s, e


def frame_count(start: int, end: int, smooth: int = 0) -> int:
    """Pictures in an animation of steps ``start..end`` with ``smooth`` in-between pictures per step."""
    return (end - start) * (smooth + 1) + 1


def animation_size(instance: Instance, length: int, width: int | None = None, smooth: int = 0,
                   start: int | None = None, end: int | None = None) -> tuple[int, int, int]:
    """(pictures, width, height) an animation would have, without drawing it (to cap the work)."""
    s, e = check_range(length, start, end)
    r = Renderer(instance, width=width or ANIMATION_WIDTH, caption=True)
    return frame_count(s, e, smooth), r.width, r.height


def _pictures(r: Renderer, instance: Instance, plan: Plan, start: int, end: int, smooth: int) -> Iterator[np.ndarray]:
    """Every picture of the animation, drawn into two alternating buffers."""
    frames = plan.frames
    bufs = [np.empty_like(r._static), np.empty_like(r._static)]
    flip = 0
    bonds_at: tuple | None = None
    flags = (None, None)
    total = plan.length

    def bonds(k: int):
        nonlocal bonds_at, flags
        polys = frames[k].polyominoes
        if polys != bonds_at:
            bonds_at = polys
            flags = bond_flags(instance, frames[k].xy, polys)
        return flags

    def label(k: int) -> str:
        move = to_string([plan.moves[k - 1]]) if k > 0 else ""
        return f"step {k}/{total}" + (f"  {move}" if move else "")

    xy = [np.array(f.xy, dtype=np.float64).reshape(-1, 2) for f in frames[start: end + 1]]
    for k in range(start, end + 1):
        east, south = bonds(k)
        yield r.draw(xy[k - start], east, south, label(k), "assembled" if frames[k].assembled else None, bufs[flip])
        flip ^= 1
        if k < end and smooth:
            a, b = xy[k - start], xy[k + 1 - start]
            for s in range(1, smooth + 1):
                t = s / (smooth + 1)
                yield r.draw(a + (b - a) * t, east, south, label(k + 1), None, bufs[flip])
                flip ^= 1


# -- GIF, streamed ---------------------------------------------------------------------------


class GifWriter:
    """Writes a looping GIF a picture at a time, each as the rectangle that changed.

    Pictures are palette-index arrays of one palette (the global colour
    table) that leave index 255 unused; Pillow's encoder compresses each
    rectangle, in which pixels that did not change are written as 255, the
    transparent index, so long unchanged runs cost almost nothing. Every
    picture is kept as a frame of its own, even one equal to the last.
    """

    def __init__(self, fp: BinaryIO, width: int, height: int, palette: np.ndarray, loop: int = 0):
        self.fp = fp
        self.size = (width, height)
        self._prev: np.ndarray | None = None
        pal = np.zeros((256, 3), dtype=np.uint8)
        pal[: len(palette)] = palette[:256]
        head = b"GIF89a" + width.to_bytes(2, "little") + height.to_bytes(2, "little")
        head += bytes([0xF7, 0, 0]) + pal.tobytes()  # global table of 256 colours, background 0
        head += b"\x21\xff\x0bNETSCAPE2.0\x03\x01" + int(loop).to_bytes(2, "little") + b"\x00"
        fp.write(head)
        self.frames = 0

    def add(self, picture: np.ndarray, duration_ms: int) -> None:
        from PIL import GifImagePlugin, Image

        if self._prev is None:
            x0, y0, crop = 0, 0, picture
            self._prev = picture.copy()
        else:
            diff = picture != self._prev
            rows = np.flatnonzero(diff.any(axis=1))
            if rows.size == 0:
                x0, y0, crop = 0, 0, picture[:1, :1]
            else:
                cols = np.flatnonzero(diff[rows[0]: rows[-1] + 1].any(axis=0))
                y0, y1, x0, x1 = int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1
                crop = np.where(diff[y0:y1, x0:x1], picture[y0:y1, x0:x1], np.uint8(TRANSPARENT))
            np.copyto(self._prev, picture)
        extra = {} if crop is picture else {"transparency": TRANSPARENT}
        im = Image.fromarray(np.ascontiguousarray(crop))  # mode L: the bytes are palette indices
        for chunk in GifImagePlugin.getdata(im, offset=(x0, y0), duration=max(20, int(duration_ms)), disposal=1, **extra):
            self.fp.write(chunk)
        self.frames += 1

    def close(self) -> None:
        self.fp.write(b";")


# -- animations ------------------------------------------------------------------------------

Progress = Callable[[int, int], None]


def _ffmpeg() -> str:
    try:
        import imageio_ffmpeg
    except ImportError as e:  # pragma: no cover
        raise RenderError("format", f"mp4 needs the imageio-ffmpeg package ({e})") from None
    return imageio_ffmpeg.get_ffmpeg_exe()


def write_animation(instance: Instance, moves: str | Sequence[Move] | Plan, out: str | os.PathLike | BinaryIO,
                    format: str | None = None, fps: float = 4.0, width: int | None = None, smooth: int = 0,
                    start: int | None = None, end: int | None = None, full_tilt: bool = False,
                    progress: Progress | None = None, hold_ms: int = 1500, threads: int = 1) -> dict:
    """A plan as a GIF or MP4: one picture per configuration, the step counter drawn in.

    Parameters
    ----------
    instance
        The board and its start configuration.
    moves
        A move string or script (``(NE)x3 S*``), expanded moves, or a
        :class:`Plan` already replayed.
    out
        A file name or a binary file object.
    format
        ``gif`` or ``mp4``; default: from the file name.
    fps
        Pictures per second of the file (1 to 60; GIF delays are whole
        hundredths of a second).
    width
        Picture width in pixels, about (default 640).
    smooth
        In-between pictures per step; tiles slide between cells (0 = none).
    start, end
        First and last configuration shown (0 = the start; default all).
    full_tilt
        Every move is a full tilt.
    progress
        Called as ``progress(done, total)`` with pictures written so far.
    hold_ms
        GIF only: the last picture stays at least this long before the loop starts again.
    threads
        MP4 only: encoder threads.

    Returns
    -------
    dict
        ``frames`` (pictures written), ``width``, ``height``, ``format``, ``steps`` (start, end).
    """
    fmt = (format or Path(str(getattr(out, "name", out))).suffix.lstrip(".")).lower()
    if fmt not in ("gif", "mp4"):
        raise RenderError("format", f"{fmt!r}: animations are gif or mp4")
    if not 1 <= float(fps) <= 60:
        raise RenderError("fps", f"{fps:g} must be between 1 and 60")
    smooth = int(smooth)
    if not 0 <= smooth <= 30:
        raise RenderError("smooth", f"{smooth} in-between pictures per step; between 0 and 30")
    if isinstance(moves, Plan):
        steps = moves.moves
        s, e = check_range(len(steps), start, end)
        plan = moves
        if len(plan.frames) < e + 1:
            raise RenderError("end", f"the plan was replayed only up to step {len(plan.frames) - 1}")
    else:
        steps = expand(moves) if isinstance(moves, str) else list(moves)
        s, e = check_range(len(steps), start, end)
        plan = plan_of(instance, steps, full_tilt, e)
    r = Renderer(instance, width=width or ANIMATION_WIDTH, caption=True)
    total = frame_count(s, e, smooth)
    pictures = _pictures(r, instance, plan, s, e, smooth)
    if fmt == "gif":
        _write_gif(r, pictures, out, fps, total, progress, hold_ms)
    else:
        _write_mp4(r, pictures, out, fps, total, progress, threads)
    return {"format": fmt, "frames": total, "width": r.width, "height": r.height, "steps": [s, e]}


def _opened(out: str | os.PathLike | BinaryIO):
    if hasattr(out, "write"):
        return out, False
    return open(out, "wb"), True


def _write_gif(r: Renderer, pictures: Iterator[np.ndarray], out, fps: float, total: int,
               progress: Progress | None, hold_ms: int) -> None:
    fp, mine = _opened(out)
    try:
        gif = GifWriter(fp, r.width, r.height, r.palette)
        delay = int(round(100.0 / fps)) * 10
        for k, pic in enumerate(pictures):
            gif.add(pic, max(delay, hold_ms) if k == total - 1 else delay)
            if progress:
                progress(k + 1, total)
        gif.close()
    finally:
        if mine:
            fp.close()


def _write_mp4(r: Renderer, pictures: Iterator[np.ndarray], out, fps: float, total: int,
               progress: Progress | None, threads: int) -> None:
    import subprocess

    exe = _ffmpeg()
    w, h = r.width + r.width % 2, r.height + r.height % 2  # yuv420p wants even sizes
    rgb = np.empty((h, w, 3), dtype=np.uint8)
    rgb[:] = BACKGROUND
    path = None
    if hasattr(out, "write"):
        fd, path = tempfile.mkstemp(suffix=".mp4")
        os.close(fd)
        target = path
    else:
        target = os.fspath(out)
    cmd = [exe, "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-vcodec", "rawvideo",
           "-s", f"{w}x{h}", "-pix_fmt", "rgb24", "-r", f"{fps:g}", "-i", "-", "-an",
           "-c:v", "libx264", "-preset", "veryfast", "-crf", "20", "-pix_fmt", "yuv420p",
           "-threads", str(max(1, int(threads))), "-movflags", "+faststart", target]
    try:
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        try:
            for k, pic in enumerate(pictures):
                rgb[: r.height, : r.width] = r.palette[pic]
                proc.stdin.write(rgb.tobytes())
                if progress:
                    progress(k + 1, total)
            proc.stdin.close()
        except BrokenPipeError:
            pass
        except BaseException:
            proc.kill()
            proc.wait()
            raise
        err = proc.stderr.read().decode(errors="replace")
        if proc.wait() != 0:
            raise RuntimeError(f"ffmpeg failed: {err.strip()[-500:]}")
        if path is not None:
            with open(path, "rb") as f:
                while chunk := f.read(1 << 20):
                    out.write(chunk)
    finally:
        if path is not None and os.path.exists(path):
            os.unlink(path)


def animation_bytes(instance: Instance, moves: str | Sequence[Move] | Plan, format: str = "gif", **kw) -> bytes:
    """:func:`write_animation` into memory; returns the file's bytes."""
    buf = io.BytesIO()
    write_animation(instance, moves, buf, format=format, **kw)
    return buf.getvalue()


def render_file(instance: Instance, out: str | os.PathLike, moves: str | Sequence[Move] = "",
                full_tilt: bool = False, width: int | None = None, fps: float = 4.0, smooth: int = 0,
                start: int | None = None, end: int | None = None, progress: Progress | None = None) -> dict:
    """Write ``out`` by its suffix: a picture (.png, .svg) of the configuration after
    the moves (up to ``end``), or an animation (.gif, .mp4) of the plan."""
    fmt = Path(out).suffix.lstrip(".").lower()
    if fmt in ("gif", "mp4"):
        return write_animation(instance, moves, out, fmt, fps=fps, width=width, smooth=smooth, start=start,
                               end=end, full_tilt=full_tilt, progress=progress)
    if fmt not in ("png", "svg"):
        raise RenderError("output", f"{str(out)!r}: the name must end in .png, .svg, .gif or .mp4")
    steps = expand(moves) if isinstance(moves, str) else list(moves)
    _, e = check_range(len(steps), 0, end)
    plan = plan_of(instance, steps, full_tilt, e)
    xy = plan.frames[-1].xy
    data = board_image(instance, fmt, xy, width)
    Path(out).write_bytes(data)
    return {"format": fmt, "frames": 1, "steps": [e, e], "bytes": len(data)}
