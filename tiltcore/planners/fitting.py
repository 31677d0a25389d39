"""Incremental construction where S grows by whatever fits X (option ``fit``).

Where every tile sticks to every other (one glue type that sticks to
itself), tiles that meet bond, and a step that must add one given cell
while keeping every other tile single fails almost always: moving S
towards one tile makes others touch it or each other. With one kind of
free tile there is no tiling to follow, so a step here ends as soon as S
has grown at all, by one tile or by a whole polyomino, at any cells, as
long as the grown S is still part of X at a place it can slide to
(engine/steps.py, ``fits_x``); tiles X does not need bond aside while
enough single tiles are left. The next step starts from the S it found.
"""

from __future__ import annotations

import numpy as np

from ..engine import goals as Gl
from .base import Limits
from .step_goals import StepGoals


class StepSearches(StepGoals):
    """Step goals and the memoised searches of their steps: what a build here needs of
    incremental.py's Builder, its subclass."""

    def step(self, state: np.ndarray, goal: Gl.Goal, key: tuple, limits: Limits,
             phase: str) -> tuple[str, str, np.ndarray | None]:
        raise NotImplementedError


#: How a step is searched, in turn, while the steps after it fail: whether tiles bond aside only
#: while single tiles are left for all of X besides S (else while polyominoes that are part of X
#: hold them), and the weight on h. Each may end on another S, from which the rest may be easier.
WAYS = ((True, 2), (False, 2), (True, 4), (False, 1))
#: How many grown S's one way of a step may end on, each one the build went on from in vain
#: ruled out for the next.
TRIES = 3


def fit_build(builder: StepSearches, limits: Limits) -> str | bool:
    """Moves that build X by steps that grow S by whatever fits, or True if the steps could not be taken."""
    a = builder.a
    n = len(a.target_cells)
    dead: set[bytes] = set()  # configurations from which every way on failed

    def grow(state: np.ndarray, sub: np.ndarray | None, moves: str) -> str | None:
        if sub is not None and len(sub) == n:
            more = slide(state)
            return None if more is None else moves + more
        if state.tobytes() in dead:
            return None
        m = 1 if sub is None else len(sub)
        shape = None if sub is None else (sub - sub[0]).tobytes()
        for singles, weight in WAYS:
            tried: list[int] = []  # keys of the grown S's this way ended on in vain
            for _ in range(TRIES):
                goal = builder.fit_goal(sub)._replace(spare=singles, scale=weight,
                                                      fit_dead=np.array(sorted(tried), np.int64))
                key = ("fit", m, shape, singles, weight, tuple(tried))
                status, more, after = builder.step(state, goal, key, limits, f"tile {m + 1}/{n}")
                grown = builder.fitting(after, m) if status == "solved" else None
                if grown is None:  # a solved step always ends on one
                    break
                done = grow(after, grown, moves + more)
                if done is not None:
                    return done
                tried.append(int(Gl.cells_key(grown, 0, len(grown))))
        dead.add(state.tobytes())
        return None

    def slide(state: np.ndarray) -> str | None:
        k = builder.fit_kind()
        place = [int(c) for c in np.sort(a.target_cells)]
        goal = builder.goal(place, (), {c: k for c in place}, state)
        goal = goal._replace(spare=True, left=np.zeros_like(goal.left))  # tiles bonded aside may stay so
        status, more, _ = builder.step(state, goal, ("fit", "slide"), limits, "slide onto X")
        return more if status == "solved" else None

    start = a.initial_state()
    done = grow(start, builder.fitting(start, 1), "")
    return True if done is None else done
