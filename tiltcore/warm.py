"""Compile the kernels once so the first real run loads them from the cache."""

from __future__ import annotations

import multiprocessing
import os
import sys
import threading
import time
from collections.abc import Callable, Iterable

from .model import Board, GlueRules, Instance, Tile


def tiny_instances() -> tuple[Instance, Instance]:
    """Two two-tile instances on a 4x3 board, without and with a fixed seed.

    Every planner solves one of them in milliseconds, which loads (or
    compiles) all the kernels it uses: the one warm-up for the CLI, the
    run launcher and the install.
    """
    glue = ("A", "A", "A", "A")
    rules = GlueRules.of([("A", "A")])
    target = ((0, 0), (1, 0))
    free = Instance(Board.open(4, 3), (Tile(0, 0, glue), Tile(2, 1, glue)), rules, target)
    seeded = Instance(Board.open(4, 3), (Tile(0, 0, glue, fixed=True), Tile(2, 1, glue)), rules, target)
    return free, seeded


#: Seconds of warming after which it is taken for compiling and said so: loading cached kernels takes well under one.
SLOW = 2.0
#: Told each planner warmed: how many are, of how many, and the one just warmed.
ProgressFn = Callable[[int, int, str], None]


#: Planners whose kernels share one compiled search loop: the goal "X assembled" on h_GD, and the
#: other goals. Warmed in processes of their own (one family each), they compile side by side.
FAMILIES = (("bfs", "gd", "ggd"), ("mmp", "mmpt", "dfp", "rrt"))


def warm(names: Iterable[str] | None = None, say: Callable[[str], None] | None = None,
         progress: ProgressFn | None = None, processes: int = 1) -> float:
    """Run planners (every built-in one by default) on the tiny instances they take.

    Returns the seconds it took: compiling on a fresh install, loading the
    cached kernels afterwards. ``auto`` runs the others, so it warms every
    built-in planner; plugins' planners only when named, since nothing
    promises that one keeps its deadline. Once warming has taken SLOW
    seconds (so it compiles), ``say`` is told so, and then how far it is
    after each planner; ``progress`` hears of every planner. With more
    ``processes``, forked processes first warm the other FAMILIES beside
    this one, which then loads what they compiled.
    """
    from . import planners

    if names is None or "auto" in names:
        names = [n for n in planners.names() if planners.get(n).fn.__module__.startswith(f"{__package__}.")]
    names = list(names)
    start = time.perf_counter()
    if processes > 1 and kernels_cached():  # loading is quick: helpers would only load the same kernels twice
        processes = 1
    beside = [[n for n in family if n in names] for family in FAMILIES[1:processes]]
    helpers = [_fork_warm(family) for family in beside if family]
    # this process warms its own family while the helpers warm theirs, then loads the rest
    first = [n for n in names if n in FAMILIES[0]] if helpers else names
    order = first + [n for n in names if n not in first]

    def join() -> None:
        for proc in helpers:
            proc.join()

    try:
        _warm_each(order, say, progress, start, before_rest=(len(first), join))
    finally:
        join()
    return time.perf_counter() - start


def kernels_cached() -> bool:
    """True if the cache holds the search loop of every family (the engine's cache is dropped whole, so all is there)."""
    from .engine.loop import search_chunk

    try:
        return len(search_chunk._cache._cache_file._load_index()) >= len(FAMILIES)
    except (AttributeError, OSError, EOFError, ValueError, TypeError):  # numba's cache is private: if unsure, cold
        return False


def _fork_warm(names: list[str]) -> multiprocessing.Process:
    """A forked process warming ``names`` (its kernels go to the shared cache)."""
    proc = multiprocessing.get_context("fork").Process(target=_warm_each, args=(names, None, None, time.perf_counter()),
                                                      daemon=True)
    proc.start()
    return proc


def _warm_each(names: list[str], say: Callable[[str], None] | None, progress: ProgressFn | None,
               start: float, before_rest: tuple[int, Callable[[], None]] | None = None) -> None:
    """Warm ``names`` in turn; ``before_rest`` ``(k, wait)``: call ``wait`` before the k-th (from 0)."""
    from . import planners

    free, seeded = tiny_instances()
    said = _Intro(say, len(names))
    timer = threading.Timer(SLOW, said)
    timer.daemon = True
    timer.start()
    try:
        for k, name in enumerate(names, 1):
            if before_rest is not None and k - 1 == before_rest[0]:
                before_rest[1]()
            spec = planners.get(name)
            for inst in (seeded,) if spec.needs_seed else (free, seeded):
                planners.solve(inst, name, timeout=60)
            if progress is not None:
                progress(k, len(names), name)
            took = time.perf_counter() - start
            if say is not None and took >= SLOW:
                said()
                say(f"compiling kernels: {k}/{len(names)} planners ready ({name}, {took:.0f} s)")
    finally:
        timer.cancel()


class _Intro:
    """Says once that the kernels are being compiled (from the timer or the loop, whichever is first)."""

    def __init__(self, say: Callable[[str], None] | None, count: int):
        self.say, self.count = say, count
        self._lock = threading.Lock()
        self._done = False

    def __call__(self) -> None:
        with self._lock:
            if self._done or self.say is None:
                return
            self._done = True
        self.say(f"compiling kernels for {self.count} planner(s): once after an install or a change to the engine,"
                 " a minute of CPU for one, two for all")


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


if __name__ == "__main__":
    took = warm(say=lambda line: print(f"tilt: {line}", file=sys.stderr, flush=True), processes=cores())
    print(f"tilt: kernels ready ({took:.1f} s)")
