"""A one-line live progress display for terminals."""

from __future__ import annotations

from typing import TextIO

from .result import Progress


class ProgressLine:
    """Callable progress sink that rewrites one terminal line."""

    def __init__(self, stream: TextIO):
        self.stream = stream
        self._width = 0

    def __call__(self, p: Progress) -> None:
        best = "-" if p.best_h is None else f"{p.best_h:g}"
        phase = f"{p.phase} " if p.phase else ""
        text = f"{phase}{p.elapsed:6.1f} s  {p.nodes:>11,} nodes  frontier {p.frontier:>10,}  best h {best}"
        if p.length is not None:
            text += f"  plan {p.length}"
        self.stream.write("\r" + text.ljust(self._width))
        self.stream.flush()
        self._width = len(text)

    def close(self) -> None:
        if self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self.stream.flush()
