"""What every planner shares: limits, progress reports, results, the registry."""

from __future__ import annotations

import math
import os
import resource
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

    Work is counted in nodes: every search charges the nodes it stored
    (:meth:`charge`) to its limits and to every limits it was made from
    (:meth:`sub`), so a budget of a part of the work is a number of nodes,
    never a share of the clock, and a run below its deadline does the same
    work on any machine. The deadline is only the user's cap; a run that
    reaches it is :attr:`capped`. Planners call :meth:`check` between
    chunks of compiled work and get back the status to stop with, if any.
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
        self._parent: Limits | None = None
        self._paced = 0.0
        self.peak_mb = 0.0
        #: Nodes charged here so far, by this part of the work and its parts.
        self.spent = 0
        #: True once the deadline stopped some of the work.
        self.capped = False

    def elapsed(self) -> float:
        return time.monotonic() - self.start

    def remaining(self) -> float:
        return self.deadline - time.monotonic()

    def past_deadline(self) -> bool:
        """True once the time limit is over."""
        return time.monotonic() >= self.deadline

    def timed(self) -> bool:
        """True if the run has a deadline."""
        return math.isfinite(self.deadline)

    def nodes_left(self) -> int | None:
        """Nodes this part of the work may still store; None for no node budget."""
        if self.max_nodes is None:
            return None
        return max(0, self.max_nodes - self.spent)

    def sub(self, nodes: int | None = None) -> "Limits":
        """Limits for a part of the work: at most ``nodes`` of the nodes left (all of them by default).

        The part keeps the deadline, the stop flag and the progress of these
        limits, and what it charges is charged here too.
        """
        left = self.nodes_left()
        if nodes is not None:
            nodes = max(0, int(nodes))
        child = Limits(None, nodes if left is None else left if nodes is None else min(nodes, left), self.max_mb,
                       self._stop, self._progress, self._every)
        child.start, child.deadline, child._parent = self.start, self.deadline, self
        return child

    def share(self, nodes: int | None) -> "Limits":
        """Like :meth:`sub`, but of exactly ``nodes`` (None: all that is left) even where parts before
        it stopped a node or two past their own budgets: a share fixed in advance then ends alike
        whether the parts run one after another here or side by side elsewhere (members.py)."""
        child = self.sub()
        if nodes is not None:
            child.max_nodes = max(0, int(nodes))
        return child

    def apart(self, nodes: int | None = None) -> "Limits":
        """Like :meth:`share`, but charging nothing here: for work whose nodes are charged later, once."""
        child = self.share(nodes)
        child._parent = None
        return child

    def forked(self, spent: int, stop: StopFn) -> "Limits":
        """These limits as a forked process working ahead sees them: the same deadline and node
        budget, ``spent`` nodes charged already, ``stop`` its stop flag, no progress and no parent."""
        child = Limits(None, self.max_nodes, self.max_mb, stop)
        child.start, child.deadline, child.spent = self.start, self.deadline, int(spent)
        return child

    def charge(self, nodes: int) -> None:
        """Count ``nodes`` of finished work here and in the limits this part was made from."""
        lim: Limits | None = self
        while lim is not None:
            lim.spent += int(nodes)
            lim = lim._parent

    def note_mb(self, mb: float) -> None:
        """Keep ``mb`` as the peak memory here and in the limits this part was made from, if it is higher."""
        lim: Limits | None = self
        while lim is not None:
            lim.peak_mb = max(lim.peak_mb, mb)
            lim = lim._parent

    def mark_capped(self) -> None:
        """Say that the deadline stopped some of this work (and so of the work it is part of)."""
        lim: Limits | None = self
        while lim is not None:
            lim.capped = True
            lim = lim._parent

    def check(self, nodes: int = 0, mb: float = 0.0) -> Status | None:
        """The status to stop with now, or None to go on; ``nodes``: stored by the search under way."""
        self.note_mb(mb)
        if self._stop is not None and self._stop():
            return Status.CANCELLED
        if time.monotonic() >= self.deadline:
            self.mark_capped()
            return Status.TIMEOUT
        if self.max_nodes is not None and self.spent + nodes >= self.max_nodes:
            return Status.BUDGET
        if mb >= self.max_mb:
            return Status.BUDGET
        return None

    def pace(self, size: int = 0) -> int:
        """Expansions for a search's next chunk: 256 to begin with (``size`` 0), then
        from the last chunk's ``size`` and time, about 20 ms of work.

        Only how often the limits are checked depends on it, never what a
        search stores or finds (the node budget ends a search at one node).
        """
        now = time.perf_counter()
        dt, self._paced = now - self._paced, now
        if size == 0:
            return 256
        if dt < 0.01:
            return min(size * 2, 1 << 22)
        if dt > 0.04:
            return max(size // 2, 16)
        return size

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


#: Nodes a second of the time limit stands for where a share of the work is
#: sized and no node budget was given (:func:`work_left`): about what the step
#: searches charge per second on the machine the shares were measured on.
NODES_PER_SECOND = 400_000


def work_left(limits: Limits) -> int | None:
    """Nodes the work under ``limits`` may still take, to size its shares by.

    Its node budget if it has one, else the whole time limit counted at
    NODES_PER_SECOND less what was charged (a number, not a reading of the
    clock, so the shares are the same on any machine), else None.
    """
    left = limits.nodes_left()
    if left is not None or not limits.timed():
        return left
    return max(0, round(NODES_PER_SECOND * (limits.deadline - limits.start)) - limits.spent)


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


def share_address_space(workers: int) -> None:
    """In a forked process, keep 1/``workers`` of what the address-space limit leaves (none: no limit),
    so that processes working side by side stay within their parent's limit."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    if soft == resource.RLIM_INFINITY:
        return
    with open("/proc/self/statm") as f:
        used = int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    resource.setrlimit(resource.RLIMIT_AS, (used + max(0, soft - used) // max(1, workers), hard))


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
    #: Takes option ``workers``: more processes give the same plan sooner.
    parallel: bool = False

    def describe(self) -> dict:
        return {
            "name": self.name,
            "summary": self.summary,
            "needs_seed": self.needs_seed,
            "complete": self.complete,
            "optimal": self.optimal,
            "parallel": self.parallel,
        }


REGISTRY: dict[str, PlannerSpec] = {}


def register(name: str, summary: str, needs_seed: bool = False, complete: bool = False, optimal: bool = False,
             parallel: bool = False):
    """Decorator that adds a planner function to the registry under ``name``."""

    def deco(fn: PlannerFn) -> PlannerFn:
        REGISTRY[name] = PlannerSpec(name, fn, summary, needs_seed, complete, optimal, parallel)
        return fn

    return deco
