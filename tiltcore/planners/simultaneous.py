"""Simultaneous construction (paper, Sec. III-A): bfs, gd (A*), ggd (greedy).

Placeholder search until the compiled engine lands: a plain breadth-first
search over simulator states.
"""

from __future__ import annotations

from collections import deque

from ..model import Instance
from ..sim import Simulator
from .base import Limits, Result, register


@register("bfs", "breadth-first search over all configurations (optimal, complete)", complete=True, optimal=True)
def bfs(instance: Instance, limits: Limits, options: dict) -> Result:
    sim = Simulator(instance)
    start = sim.pos.copy()
    seen = {start.tobytes(): ""}
    todo = deque([start])
    while todo:
        if len(seen) % 256 == 0 and (status := limits.check(len(seen))):
            return Result(status, nodes=len(seen))
        pos = todo.popleft()
        path = seen[pos.tobytes()]
        sim.pos = pos
        if sim.assembled():
            return Result("solved", moves=path, nodes=len(seen))
        for m in "NESW":
            sim.pos = pos.copy()
            if sim.step(m):
                key = sim.pos.tobytes()
                if key not in seen:
                    seen[key] = path + m
                    todo.append(sim.pos.copy())
    return Result("infeasible", nodes=len(seen))
