"""Animations of plans: the sequence of pictures, and GIF and MP4 files of it.

:func:`write_animation` replays a plan (:mod:`.plans`), draws one picture per
configuration, plus in-between pictures for smooth motion, with the step
counter in the caption band (:mod:`.raster`), and streams them either to the
GIF writer (:mod:`.gif`) or, as RGB, to the ffmpeg binary that imageio-ffmpeg
ships, for MP4.
"""

from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path
from typing import BinaryIO, Callable, Iterator, Sequence

import numpy as np

from ..model import Instance
from ..moves import Move, expand, to_string
from .bonds import bond_flags
from .gif import GifWriter
from .plans import Plan, check_range, frame_count, plan_of
from .raster import Renderer
from .style import ANIMATION_WIDTH, BACKGROUND, RenderError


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
