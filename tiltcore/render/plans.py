"""Plans replayed into configurations, and the step ranges an animation shows.

A move string or script is played with the simulator into one frame per
step (:func:`plan_of`); :func:`check_range` and :func:`frame_count` check and
measure the part of it that gets drawn. No drawing here: the animation and
file writers take their frames from this module.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from ..model import Instance
from ..moves import Move, expand
from ..sim import Frame, Simulator
from .style import RenderError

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
