"""Compile the kernels once so the first real run loads them from the cache."""

from __future__ import annotations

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


def warm(names: Iterable[str] | None = None, say: Callable[[str], None] | None = None,
         progress: ProgressFn | None = None) -> float:
    """Run planners (every built-in one by default) on the tiny instances they take.

    Returns the seconds it took: compiling on a fresh install, loading the
    cached kernels afterwards. ``auto`` runs the others, so it warms every
    built-in planner; plugins' planners only when named, since nothing
    promises that one keeps its deadline. Once warming has taken SLOW
    seconds (so it compiles), ``say`` is told so, and then how far it is
    after each planner; ``progress`` hears of every planner.
    """
    from . import planners

    if names is None or "auto" in names:
        names = [n for n in planners.names() if planners.get(n).fn.__module__.startswith(f"{__package__}.")]
    names = list(names)
    free, seeded = tiny_instances()
    start = time.perf_counter()
    said = _Intro(say, len(names))
    timer = threading.Timer(SLOW, said)
    timer.daemon = True
    timer.start()
    try:
        for k, name in enumerate(names, 1):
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
    return time.perf_counter() - start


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
                 " a few minutes on one core")


if __name__ == "__main__":
    print(f"tilt: kernels ready ({warm(say=lambda line: print(f'tilt: {line}', file=sys.stderr, flush=True)):.1f} s)")
