"""Compile the kernels once so the first real run loads them from the cache."""

from __future__ import annotations

import time
from collections.abc import Iterable


def warm(names: Iterable[str] | None = None) -> float:
    """Run planners (every one by default) on a tiny instance, one with a seed where they need one.

    Returns the seconds it took: compiling on a fresh install, loading the
    cached kernels afterwards. ``auto`` runs the others, so it warms them all.
    """
    from . import planners
    from .model import Board, GlueRules, Instance, Tile

    names = list(planners.names() if names is None or "auto" in names else names)

    start = time.perf_counter()
    glue = ("A", "A", "A", "A")
    rules = GlueRules.of([("A", "A")])
    free = Instance(Board.open(4, 3), (Tile(0, 0, glue), Tile(2, 1, glue)), rules, ((0, 0), (1, 0)))
    seeded = Instance(Board.open(4, 3), (Tile(0, 0, glue, fixed=True), Tile(2, 1, glue)), rules, ((0, 0), (1, 0)))
    for name in names:
        spec = planners.get(name)
        for inst in (seeded,) if spec.needs_seed else (free, seeded):
            planners.solve(inst, name, timeout=60)
    return time.perf_counter() - start


if __name__ == "__main__":
    print(f"tilt: kernels ready ({warm():.1f} s)")
