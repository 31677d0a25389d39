"""Step searches of incremental construction done ahead, in forked helper processes.

A build tries the cells that may come next one after another
(incremental.py), and most of its work goes into steps that fail before
one succeeds. Each step search's outcome depends only on its start, its
goal and its node budget, so while the build searches one cell, helpers
forked from it search the cells it would try next, and the build takes an
outcome from them when it gets there. It charges what searching itself
would have charged and takes an outcome only where its own budget would
have ended the same way (ahead.Window.holds), so the plan and the nodes
are those of a build without helpers: only the wall time changes.

A helper searches one step at a time, the next the build has not reached
that no one searches yet. When the build comes to a step a helper is on,
it searches the next such step itself meanwhile (its outcome kept like a
helper's), and waits only when there is none; a step no one searched
ahead it searches as it would alone.
"""

from __future__ import annotations

import os
from multiprocessing.connection import Connection
from multiprocessing.connection import wait as wait_any
from typing import Any, Callable, Hashable, Iterable

import numpy as np

from .ahead import Window, start_helper, stop_helpers
from .base import Limits, share_address_space

#: Searches one step from a start to a goal within the limits given.
StepFn = Callable[[np.ndarray, Any, Limits], Window]
#: Seconds between two looks at the limits while waiting for a helper.
POLL = 0.05


class StepsAhead:
    """``helpers`` forked processes searching the steps :meth:`ask` hands them."""

    def __init__(self, search: StepFn, helpers: int, limits: Limits):
        timeout = limits.remaining() if limits.timed() else None
        started = [start_helper(_helper_main, search, timeout, limits.max_mb / (helpers + 1), helpers + 1)
                   for _ in range(helpers)]
        self.conns: list[Connection] = [conn for conn, _ in started]
        self.procs = [proc for _, proc in started]
        self.search = search
        #: The steps the build may take next that no one searches yet, in its order.
        self.pending: list[tuple[Hashable, np.ndarray, Any, int]] = []
        #: The step each busy helper searches, by helper.
        self.busy: dict[int, Hashable] = {}
        self.found: dict[Hashable, Window] = {}
        self.dead: set[int] = set()
        self.asked = 0  # steps handed to helpers
        self.searched = 0  # steps the build searched ahead while a helper had the one it needed
        self.taken = 0  # outcomes the build took

    def ask(self, steps: Iterable[tuple[Hashable, np.ndarray, Any, int]]) -> None:
        """The steps (key, start, goal, node budget) the build may take next, in the order it would:
        handed to idle helpers now and as they free."""
        self.pending = [s for s in steps if s[0] not in self.found]
        self._collect(0)

    def _hand_out(self) -> None:
        """The first pending steps no one searches yet, one to each idle helper."""
        idle = [h for h in range(len(self.conns)) if h not in self.busy and h not in self.dead]
        while idle and self.pending:
            key, start, goal, budget = self.pending.pop(0)
            if key in self.found or key in self.busy.values():
                continue
            h = idle.pop(0)
            try:
                self.conns[h].send((start, goal, budget))
            except (BrokenPipeError, OSError):
                self.dead.add(h)
                self.pending.insert(0, (key, start, goal, budget))
                continue
            self.busy[h] = key
            self.asked += 1

    def take(self, key: Hashable, limits: Limits) -> Window | None:
        """The outcome of step ``key`` searched ahead, or None if no helper took it.

        While a helper is on it, the build searches the next pending step
        itself (charging nothing: the outcome waits to be taken like a
        helper's), or waits if there is none, as long as the limits allow.
        """
        self._collect(0)
        while key not in self.found and key in self.busy.values():
            if limits.check() is not None:
                return None
            if self.pending:
                other, start, goal, budget = self.pending.pop(0)
                if other not in self.found and other not in self.busy.values():
                    self.found[other] = self.search(start, goal, limits.apart(budget))
                    self.searched += 1
                self._collect(0)
            else:
                self._collect(POLL)
        got = self.found.pop(key, None)
        self.taken += got is not None
        return got

    def _collect(self, timeout: float) -> None:
        """Outcomes the busy helpers have sent, waiting up to ``timeout`` seconds for the first."""
        conns = [self.conns[h] for h in self.busy]
        for conn in wait_any(conns, timeout=timeout):
            h = self.conns.index(conn)
            key = self.busy.pop(h)
            try:
                self.found[key] = conn.recv()
            except (EOFError, OSError):
                self.dead.add(h)  # a helper that died takes no more steps
        self._hand_out()

    def close(self) -> None:
        """Stop the helpers."""
        stop_helpers(self.procs, self.conns)
        self.procs, self.conns, self.busy = [], [], {}


def _helper_main(conn: Connection, search: StepFn, timeout: float | None, max_mb: float, share: int) -> None:
    """Body of a helper: each step asked for searched, its outcome down the pipe, until the build stops it."""
    share_address_space(share)
    limits = Limits(timeout, None, max_mb)
    try:
        while True:
            start, goal, budget = conn.recv()
            conn.send(search(start, goal, limits.sub(budget)))
    except (EOFError, BrokenPipeError, OSError, MemoryError):
        pass
    finally:
        os._exit(0)
