"""Raster pictures: the palette-index renderer and PNG output.

A picture is an array of palette indices (one byte a pixel, one palette for
everything). :class:`Renderer` draws the board (walls, floor, target) once;
each picture copies it and writes the tiles, rings and bonds with one
fancy-indexed assignment each, and the caption from cached glyphs, so a
picture costs about the same on a 120x120 board as on a small one. The GIF
and MP4 writers (:mod:`.gif`, :mod:`.video`) build on these arrays.
"""

from __future__ import annotations

import io
from typing import Sequence

import numpy as np

from ..model import Instance
from .bonds import configuration
from .style import (_BODY, _BOND_LONG, _BOND_SHORT, _HALO_IN, _HALO_OUT, _LINE, _MARK_AT, _MARK_LONG, _MARK_SHORT,
                    _RIM, _SEED_R, BACKGROUND, BOND, DONE, EDGE, FLOOR, GRID, HALO, HALO_FROM, MAX_CELL, MIN_CELL,
                    RGB, SEED, TARGET_FILL, TARGET_LINE, TEXT, WALL, Colours, RenderError, cell_size)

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
