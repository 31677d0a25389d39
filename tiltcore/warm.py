"""Compile the kernels once so the first real run loads them from the cache."""

from __future__ import annotations

import time


def warm() -> float:
    """Run every kernel on a tiny instance; return the seconds it took."""
    from . import planners
    from .model import Board, GlueRules, Instance, Tile

    start = time.perf_counter()
    inst = Instance(
        Board.open(4, 3),
        (Tile(0, 0, ("A", "A", "A", "A")), Tile(2, 1, ("A", "A", "A", "A"))),
        GlueRules.of([("A", "A")]),
        ((0, 0), (1, 0)),
    )
    for name in planners.names():
        planners.solve(inst, name, timeout=30)
    return time.perf_counter() - start


if __name__ == "__main__":
    print(f"tilt: kernels ready ({warm():.1f} s)")
