"""Lower bounds on the plan length: what a search has proved about the optimum.

Three sources, each never above the length of a shortest plan:

- h_GD of the start: admissible (every step brings a tile at most one cell
  closer to X, heuristics.py), so no plan is shorter;
- breadth-first search: when the next node to expand lies at depth d, every
  configuration within d steps was generated and none was assembled (or it
  was pruned as unable to lead to X), so the optimum is at least d + 1;
- A* on h_GD, which is consistent: the smallest f = g + h on the heap is
  at most the length of a shortest plan, and a search that ran out of nodes
  under a length cap proves there is no plan shorter than the cap.

Weighted A* proves none of this (it keeps the first g it finds for a
configuration): only the start's h_GD is kept from it.

Only for searches whose goal is X assembled (not a step or a configuration).
"""

from __future__ import annotations

import numpy as np

from ..engine.arrays import Arrays
from ..engine.goals import GD, NO_FCAP, empty_goal, is_gd_goal
from ..engine.heuristics import PRUNED
from ..engine.search import (
    ASTAR, BFS, F_SHIFT, HEAD, HEAPSIZE, NODES, WEIGHT_ONE, Caches, Outcome, Problem, Search, Work, evaluate_root,
    make_problem, make_work, new_caches,
)


def h_gd(P: Problem, W: Work, C: Caches, pos: np.ndarray) -> int | None:
    """h_GD of configuration ``pos`` under problem ``P`` (0 if assembled); None if it is pruned."""
    done, h, _, _ = evaluate_root(pos, P, empty_goal(GD, pos.dtype), W, C)
    if done:
        return 0
    return None if int(h) == PRUNED else int(h)


def start_bound(search: Search) -> int | None:
    """h_GD of the search's root under the search's own problem; None if it is pruned."""
    return h_gd(search.P, search.W, search.C, search.root)


def instance_bound(a: Arrays) -> int | None:
    """h_GD of an instance's start with the sound pruning rules; None if the start is pruned."""
    return h_gd(make_problem(a, alt_stop=True, prune=True), make_work(a), new_caches(a, 10), a.initial_state())


def search_bound(search: Search, out: Outcome) -> int | None:
    """The lower bound a finished search over "X assembled" proves (see module docstring).

    A solved breadth-first or A* search gives its plan's length; an A*
    search exhausted under a length cap gives the cap; an exhausted search
    without one proves no plan at all (None).
    """
    if search.weight != WEIGHT_ONE:
        return start_bound(search)  # weighted A* proves nothing of its own
    fcap = int(search.G.fcap)
    capped = search.mode == ASTAR and fcap < NO_FCAP and not is_gd_goal(search.G)  # GoalGD ignores fcap
    if out.status == "solved":
        return len(out.moves) if search.mode in (BFS, ASTAR) else start_bound(search)
    if out.status == "infeasible":
        return fcap if capped else None
    h = start_bound(search)
    if h is None:
        return None
    if search.mode == BFS:
        head = int(search.sc[HEAD])
        if head < int(search.sc[NODES]):
            h = max(h, len(search.path(head)) + 1)
    elif search.mode == ASTAR and int(search.sc[HEAPSIZE]) > 0:
        h = max(h, int(search.D.heap[0]) >> F_SHIFT)
    return h
