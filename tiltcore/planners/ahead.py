"""Window searches of a shortening pass done ahead, in forked helper processes.

A pass of window searches (shorten.Shortener.windows) walks the plan from
its start. Which windows it reaches depends on what the ones before it
found, but each search's outcome depends only on its two configurations
and its node budget. So helpers forked at the start of a pass search the
windows from the plan's end backwards and send each outcome down a pipe;
the walk takes an outcome from them when it is there and searches itself
when it is not. It charges what searching itself would have charged and
takes an outcome only where its own budget would have given the same one,
so the plan and the nodes are the same with any number of helpers: only
the wall time changes.
"""

from __future__ import annotations

import multiprocessing
import os
from dataclasses import dataclass
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from typing import Callable

import numpy as np

from .base import Limits, share_address_space

#: Passes of fewer windows than this are walked without helpers: forking costs more than it saves.
MIN_WINDOWS = 24

#: Searches window ``(i, j)`` within the limits given: ``(status, moves, nodes, megabytes)``.
WindowFn = Callable[[int, int, Limits], tuple[str, str, int, float]]


@dataclass(frozen=True)
class Window:
    """What a helper's search of one window (or one step, steps_ahead.py) gave, on a budget of
    ``budget`` nodes: a step's searches and its final configuration too."""

    status: str
    moves: str
    nodes: int
    mb: float
    budget: int
    final: np.ndarray | None = None
    searches: int = 1

    def holds(self, budget: int) -> bool:
        """True if a search of this window on ``budget`` nodes ends the same way.

        A search that ended below both budgets ends the same on either; one
        that ran out ran out of the same budget.
        """
        if self.status in ("solved", "infeasible"):
            return self.nodes < budget and self.nodes < self.budget
        return self.status == "budget" and budget == self.budget and self.nodes >= budget


class Ahead:
    """Helpers searching ``spans`` (the windows of one pass, in walking order) from the last one back."""

    def __init__(self, search: WindowFn, spans: list[tuple[int, int]], helpers: int, budget: int, limits: Limits):
        self.found: dict[int, Window] = {}
        order = list(reversed(spans))
        timeout = limits.remaining() if limits.timed() else None
        started = [start_helper(_helper_main, search, order[h::helpers], budget, timeout,
                                limits.max_mb / (helpers + 1), helpers + 1) for h in range(helpers)]
        self.conns: list[Connection] = [conn for conn, _ in started]
        self.procs = [proc for _, proc in started]

    def take(self, i: int) -> Window | None:
        """The helpers' outcome of the window starting at ``i``, if one has come."""
        for conn in self.conns:
            try:
                while conn.poll():
                    k, outcome = conn.recv()
                    self.found[k] = outcome
            except (EOFError, OSError):
                continue
        return self.found.pop(i, None)

    def close(self) -> None:
        """Stop the helpers."""
        stop_helpers(self.procs, self.conns)
        self.procs, self.conns = [], []


def start_helper(target: Callable[..., None], *args: object) -> tuple[Connection, BaseProcess]:
    """A daemon process forked from this one running ``target(its end of a pipe, *args)``; this end."""
    ctx = multiprocessing.get_context("fork")
    here, there = ctx.Pipe()
    proc = ctx.Process(target=target, args=(there, *args), daemon=True)
    proc.start()
    there.close()
    return here, proc


def may_fork() -> bool:
    """False in a daemonic process (a Dask worker, say), which may not have children of its own."""
    return not multiprocessing.current_process().daemon


def stop_helpers(procs: list[BaseProcess], conns: list[Connection]) -> None:
    """Kill the helper processes and close their pipes."""
    for proc in procs:
        proc.kill()
    for proc, conn in zip(procs, conns):
        proc.join()
        conn.close()


def helpers_for(workers: int, windows: int) -> int:
    """Helper processes a pass of ``windows`` windows gets when the solve may use ``workers`` processes."""
    return max(0, workers - 1) if windows >= MIN_WINDOWS and may_fork() else 0


def _helper_main(conn: Connection, search: WindowFn, spans: list[tuple[int, int]], budget: int,
                 timeout: float | None, max_mb: float, share: int) -> None:
    """Body of a helper: each window's outcome down the pipe, until the walk stops it or the windows end."""
    share_address_space(share)
    limits = Limits(timeout, None, max_mb)
    try:
        for i, j in spans:
            if limits.check() is not None:
                break
            status, moves, nodes, mb = search(i, j, limits.sub(budget))
            conn.send((i, Window(status, moves, nodes, mb, budget)))
    except (BrokenPipeError, OSError, MemoryError):
        pass
    finally:
        os._exit(0)
