"""Compile the kernels once so the first real run loads them from the cache."""

from __future__ import annotations

import time
from collections.abc import Iterable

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


def warm(names: Iterable[str] | None = None) -> float:
    """Run planners (every built-in one by default) on the tiny instances they take.

    Returns the seconds it took: compiling on a fresh install, loading the
    cached kernels afterwards. ``auto`` runs the others, so it warms every
    built-in planner; plugins' planners only when named, since nothing
    promises that one keeps its deadline.
    """
    from . import planners

    if names is None or "auto" in names:
        names = [n for n in planners.names() if planners.get(n).fn.__module__.startswith(f"{__package__}.")]
    names = list(names)
    free, seeded = tiny_instances()
    start = time.perf_counter()
    for name in names:
        spec = planners.get(name)
        for inst in (seeded,) if spec.needs_seed else (free, seeded):
            planners.solve(inst, name, timeout=60)
    return time.perf_counter() - start


if __name__ == "__main__":
    print(f"tilt: kernels ready ({warm():.1f} s)")
