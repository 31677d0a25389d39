"""What every planner shares: limits, progress reports, results, the registry."""

from __future__ import annotations

import math
import os
import threading
import time
from dataclasses import dataclass
from typing import Callable

from ..model import Instance
from ..result import Progress, Result, Status


class PlannerError(ValueError):
    """A planner that cannot take this instance (say, ``dfp`` without a seed)."""

    field = "planner"


ProgressFn = Callable[[Progress], None]
StopFn = Callable[[], bool]


class Limits:
    """Deadline, node and memory budgets, stop flag and progress, in one place.

    Planners call :meth:`check` between chunks of compiled work (a chunk lasts
    a few tens of milliseconds) and get back the status to stop with, if any.
    """

    def __init__(
        self,
        timeout: float | None = None,
        max_nodes: int | None = None,
        max_mb: float | None = None,
        stop: StopFn | threading.Event | None = None,
        progress: ProgressFn | None = None,
        progress_every: float = 0.5,
    ):
        self.start = time.monotonic()
        self.deadline = self.start + timeout if timeout is not None else math.inf
        self.max_nodes = max_nodes
        self.max_mb = max_mb if max_mb is not None else default_max_mb()
        if isinstance(stop, threading.Event):
            stop = stop.is_set
        self._stop = stop
        self._progress = progress
        self._every = progress_every
        self._last_report = -math.inf
        self.peak_mb = 0.0

    def elapsed(self) -> float:
        return time.monotonic() - self.start

    def remaining(self) -> float:
        return self.deadline - time.monotonic()

    def sub(self, seconds: float) -> "Limits":
        """Limits for a part of the work: at most ``seconds`` of what is left."""
        child = Limits(max(0.0, min(seconds, self.remaining())), self.max_nodes, self.max_mb, self._stop, self._progress, self._every)
        child._parent = self  # type: ignore[attr-defined]
        return child

    def check(self, nodes: int = 0, mb: float = 0.0) -> Status | None:
        """The status to stop with now, or None to go on."""
        self.peak_mb = max(self.peak_mb, mb)
        parent = getattr(self, "_parent", None)
        if parent is not None:
            parent.peak_mb = max(parent.peak_mb, mb)
        if self._stop is not None and self._stop():
            return Status.CANCELLED
        if time.monotonic() >= self.deadline:
            return Status.TIMEOUT
        if self.max_nodes is not None and nodes >= self.max_nodes:
            return Status.BUDGET
        if mb >= self.max_mb:
            return Status.BUDGET
        return None

    def report(
        self, nodes: int, frontier: int, best_h: float | None, phase: str = "", force: bool = False,
        length: int | None = None,
    ) -> None:
        """Send progress at most every ``progress_every`` seconds (``force``: now); ``length``: the best plan's."""
        if self._progress is None:
            return
        now = time.monotonic()
        if force or now - self._last_report >= self._every:
            self._last_report = now
            self._progress(Progress(nodes, frontier, best_h, now - self.start, phase, length))


def default_max_mb() -> float:
    """Memory budget of a search: a share of the machine's RAM, or TILT_MAX_MB."""
    env = os.environ.get("TILT_MAX_MB")
    if env:
        return float(env)
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**20
    except (ValueError, OSError):
        total = 8192.0
    return max(256.0, 0.6 * total)


PlannerFn = Callable[[Instance, Limits, dict], Result]


@dataclass(frozen=True)
class PlannerSpec:
    """A registered planner: its function and what it needs of an instance."""

    name: str
    fn: PlannerFn
    summary: str
    needs_seed: bool = False
    complete: bool = False
    optimal: bool = False

    def describe(self) -> dict:
        return {
            "name": self.name,
            "summary": self.summary,
            "needs_seed": self.needs_seed,
            "complete": self.complete,
            "optimal": self.optimal,
        }


REGISTRY: dict[str, PlannerSpec] = {}


def register(name: str, summary: str, needs_seed: bool = False, complete: bool = False, optimal: bool = False):
    """Decorator that adds a planner function to the registry under ``name``."""

    def deco(fn: PlannerFn) -> PlannerFn:
        REGISTRY[name] = PlannerSpec(name, fn, summary, needs_seed, complete, optimal)
        return fn

    return deco
