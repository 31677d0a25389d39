"""Simultaneous construction (paper, Sec. III-A): ``bfs``, ``gd`` (A*), ``ggd`` (greedy).

All three search the configurations of the whole instance with the
compiled engine, pruned only by sound rules, so an exhausted search proves
the instance infeasible.
"""

from __future__ import annotations

from ..engine.arrays import compile_instance
from ..engine.search import Search
from ..model import Instance
from .base import Limits, Result, register
from .bounds import search_bound


def run_search(instance: Instance, limits: Limits, mode: str, options: dict) -> Result:
    """One engine search turned into a planner result."""
    search = Search(
        compile_instance(instance), mode,
        alt_stop=bool(options.get("alt_stop", True)), prune=bool(options.get("prune", True)),
    )
    out = search.run(limits)
    extra = {"expanded": out.expanded, "pruned": out.pruned}
    if out.best_h is not None:
        extra["best_h"] = out.best_h
    return Result(out.status, moves=out.moves, nodes=out.nodes, peak_mb=out.peak_mb, extra=extra,
                  lower_bound=search_bound(search, out))


@register("bfs", "breadth-first search: shortest plans, proves infeasibility", complete=True, optimal=True)
def bfs(instance: Instance, limits: Limits, options: dict) -> Result:
    return run_search(instance, limits, "bfs", options)


@register("gd", "A* with the greatest-distance heuristic h_GD: shortest plans", complete=True, optimal=True)
def gd(instance: Instance, limits: Limits, options: dict) -> Result:
    return run_search(instance, limits, "astar", options)


@register("ggd", "greedy best-first search on h_GD: fast, plans not shortest", complete=True)
def ggd(instance: Instance, limits: Limits, options: dict) -> Result:
    return run_search(instance, limits, "greedy", options)
