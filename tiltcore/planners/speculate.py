"""Refining a later member's plan while the members before it still run (``auto`` on several workers).

A later member's plan counts only once every member before it has ended
without a verdict, and ``auto`` refines it only then. But a member that
ends by using up its node share has charged exactly that share, a number
fixed before any member ran. So, guessing that the members still running
will end that way, the nodes charged before refinement, and with them the
whole refinement, are known as soon as the plan is. A forked process on the
free core refines the plan on that guess; ``auto`` keeps what it found only
if the refinement due depends on the same things (the plan, its lower
bound and the nodes refinement may take), and refines the plan itself
otherwise. The plan is the same either way, only
sooner when the guess holds.
"""

from __future__ import annotations

import multiprocessing
import os
from multiprocessing.connection import Connection
from multiprocessing.synchronize import Event
from typing import Callable, Hashable

from ..result import Result
from .base import Limits, share_address_space
from .members import POLL, STOP_GRACE

#: Refines a solved result in place within the limits given, on as many processes as the function
#: says when asked (portfolio.polish).
PolishFn = Callable[[Result, Limits, Callable[[], int]], None]


class Speculation:
    """``out``'s plan refined in a forked process under ``guess``, the limits as they would be
    once the members before it have ended; ``key`` is all that refinement depends on. It runs
    on one process until :meth:`take` says the members have ended, then on ``workers``."""

    def __init__(self, polish: PolishFn, out: Result, guess: Limits, key: Hashable, workers: int):
        self.key = key
        ctx = multiprocessing.get_context("fork")
        self.free = ctx.Event()
        self.conn, there = ctx.Pipe()
        # not a daemon: its window searches fork helpers of their own (ahead.py); drop() ends it
        self.proc = ctx.Process(target=_main, args=(there, polish, out, guess, workers, self.free))
        self.proc.start()
        there.close()

    def holds(self, key: Hashable) -> bool:
        """True if the refinement that is due depends on what this one did."""
        return key == self.key

    def take(self, out: Result, limits: Limits) -> bool:
        """Wait for the refinement and put it in ``out``, its nodes charged to ``limits``;
        False if the process ended without one. A cancel or the deadline stops it as it
        would stop the refinement itself."""
        self.free.set()
        stopped = False
        while not self.conn.poll(POLL):  # a process that died closes its end: poll says so
            if not stopped and limits.check() is not None:
                try:
                    self.conn.send("stop")
                except OSError:  # it ended just now: poll will say so
                    pass
                stopped = True
            limits.report(limits.spent, 0, None, "refining the plan")
        try:
            d = self.conn.recv()
        except (EOFError, OSError):
            d = None
        self.drop()
        if d is None:
            return False
        out.moves, out.lower_bound = d["moves"], d["lower_bound"]
        out.extra.update(d["extra"])
        limits.charge(d["spent"])
        limits.note_mb(d["peak_mb"])
        if d["capped"]:
            limits.mark_capped()
        return True

    def drop(self) -> None:
        """End the process, whatever it was doing: asked to stop first, so that it stops its helpers."""
        if self.proc.is_alive():
            try:
                self.conn.send("stop")
            except OSError:
                pass
            self.proc.join(STOP_GRACE)
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join()
        self.conn.close()


def _main(conn: Connection, polish: PolishFn, out: Result, guess: Limits, workers: int, free: Event) -> None:
    """Body of the forked process: its share of the address space, the refinement, what it found down the pipe."""
    share_address_space(workers)
    lim = guess.forked(guess.spent, conn.poll)
    before = dict(out.extra)
    try:
        polish(out, lim, lambda: workers if free.is_set() else 1)
        d: dict | None = {
            "moves": out.moves, "lower_bound": out.lower_bound, "spent": lim.spent - guess.spent,
            "peak_mb": lim.peak_mb, "capped": lim.capped,
            "extra": {k: v for k, v in out.extra.items() if k not in before or before[k] != v},
        }
    except MemoryError:
        d = None
    try:
        conn.send(d)
    finally:
        os._exit(0)
