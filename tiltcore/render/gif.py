"""A streaming GIF encoder for palette-index pictures.

Each picture is written as soon as it is drawn, as the rectangle that
changed since the last one (Pillow's LZW encoder does the compression), so
long animations need neither all pictures in memory nor a full frame per
step. It only knows arrays and a palette, not boards.
"""

from __future__ import annotations

from typing import BinaryIO

import numpy as np

from .raster import TRANSPARENT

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
