"""A rapidly-exploring random tree over configurations (paper, Sec. III-C): ``rrt``.

Random configurations are drawn; the tree node nearest to one by the
Hausdorff cost-to-go (shortest-path distances between tiles of one kind,
infinite when a polyomino of the node does not fit one of the random
configuration's) is expanded towards it by a greedy search of 40 expansions.
In 5 % of the iterations the node nearest the goal (by h_GD) is expanded by
a GGD search instead, and a node that comes within 7 of the goal gets a
500-expansion GGD search. The point is memory: the tree keeps only sparse
configurations, and the searches reuse their arrays.
"""

from __future__ import annotations

import numpy as np

from ..engine import goals as Gl
from ..engine.arrays import compile_instance
from ..engine.search import Search, evaluate_root, make_problem, make_work, new_caches
from ..model import Instance
from .base import Limits, Result, register
from .shorten import maybe_shorten

EXPAND_STEPS = 40
GOAL_BIAS = 0.05
GOAL_STEPS = 50
NEAR_GOAL = 7
NEAR_GOAL_STEPS = 500


class Tree:
    """Tree nodes in flat arrays: configuration, parent, moves from the parent, h_GD."""

    def __init__(self, n: int, dtype: type, cap: int = 256):
        self.states = np.zeros((cap, n), dtype)
        self.parent = np.zeros(cap, np.int32)
        self.dist = np.zeros(cap, np.int64)
        self.feasible = np.ones(cap, np.uint8)
        self.moves: list[str] = []
        self.index: dict[bytes, int] = {}
        self.size = 0

    def add(self, state: np.ndarray, parent: int, moves: str, dist: int) -> int | None:
        """Store a configuration not yet in the tree; its index, or None."""
        key = state.tobytes()
        if key in self.index:
            return None
        if self.size == self.states.shape[0]:
            for name in ("states", "parent", "dist", "feasible"):
                old = getattr(self, name)
                new = np.zeros((2 * old.shape[0],) + old.shape[1:], old.dtype)
                new[: old.shape[0]] = old
                setattr(self, name, new)
            self.feasible[self.size:] = 1
        i = self.size
        self.states[i] = state
        self.parent[i] = parent
        self.dist[i] = dist
        self.moves.append(moves)
        self.index[key] = i
        self.size += 1
        return i

    def path(self, i: int) -> str:
        out = []
        while i > 0:
            out.append(self.moves[i])
            i = int(self.parent[i])
        return "".join(reversed(out))

    def closest_to_goal(self) -> int:
        """The feasible node with the smallest h_GD (the first node if none is feasible)."""
        d = np.where(self.feasible[: self.size] == 1, self.dist[: self.size], np.iinfo(np.int64).max)
        i = int(np.argmin(d))
        return i if self.feasible[i] else 0

    def megabytes(self) -> float:
        arrays = self.states.nbytes + self.parent.nbytes + self.dist.nbytes + self.feasible.nbytes
        # the index keeps one key (a bytes copy of a state) and one int per node
        index = self.size * (self.states.shape[1] * self.states.itemsize + 120)
        moves = sum(len(m) for m in self.moves) + 60 * len(self.moves)
        return (arrays + index + moves) / 2**20


class RRT:
    """The planner's state: the tree, the reusable searches, the random configuration's tables."""

    def __init__(self, instance: Instance, seed: int = 0):
        a = compile_instance(instance)
        self.a = a
        self.rng = np.random.default_rng(seed)
        self.P = make_problem(a, alt_stop=True, prune=True)
        self.W = make_work(a)
        self.C = new_caches(a, 10)
        self.gd_goal = Gl.empty_goal(Gl.GD, a.dtype)
        n = a.n
        self.cfg = Gl.config_goal(Gl.CONFIG, n, a.cells, len(a.kind_glues), a.dtype)
        self.to_goal = Search(a, "greedy", problem=self.P, work=self.W, caches=self.C, goal=self.gd_goal, cap=1024)
        self.to_config = Search(a, "greedy", problem=self.P, work=self.W, caches=self.C, goal=self.cfg, cap=256)
        self.scratch = a.scratch()
        movable = a.fixed == 0
        self.movable = movable.astype(np.uint8)
        taken = {int(c) for c in a.initial_state()[~movable]}
        self.free_cells = np.array([c for c in np.nonzero(a.blocked == 0)[0] if int(c) not in taken], np.int64)
        self.tree = Tree(n, a.dtype)
        self.solution: str | None = None
        self.iterations = 0

    # -- helpers -----------------------------------------------------------------------------
    def goal_distance(self, state: np.ndarray) -> tuple[bool, int]:
        """(assembled, h_GD) of a configuration; h is PRUNED when it can never reach X."""
        done, h, _, _ = evaluate_root(state, self.P, self.gd_goal, self.W, self.C)
        return bool(done), int(h)

    def random_configuration(self) -> None:
        """Draw tiles onto random open cells and fill the cost-to-go tables for it."""
        a = self.a
        state = a.initial_state()
        pick = self.rng.integers(0, 2**62, size=a.n)
        Gl.random_state(state, self.free_cells, self.movable, a.group_start, pick)
        Gl.load_config(self.cfg, state, a, self.scratch, self.W.queue)

    def nearest(self) -> tuple[int, int]:
        a, s, g, t, W = self.a, self.scratch, self.cfg, self.tree, self.W
        i, d = Gl.nearest_state(
            t.states, t.size, a.kind, a.fixed, a.has_seed, a.stick, a.offs, a.group_start, g.cfg_state,
            g.cfg_dist, g.cfg_kmin, g.cfg_occ, g.cfg_label, s.occ, s.labels, s.stack, W.psize, W.pstart, W.pcells,
        )
        return int(i), int(d)

    def expand(self, search: Search, node: int, goal: Gl.Goal, steps: int) -> tuple[np.ndarray, str, int] | None:
        """Run ``steps`` expansions from a tree node: (best configuration, moves, its h), or None.

        A plan found on the way is kept in :attr:`solution`.
        """
        search.reset(self.tree.states[node], goal)
        first = search.start()
        if first is not None:
            if first.status == "solved":
                self.solution = self.tree.path(node) + first.moves
            return None
        status = search.run_bounded(steps)
        if status == "solved":
            self.solution = self.tree.path(node) + search.path(search.goal_node())
            return None
        best = search.best_node()
        return search.state(best), search.path(best), int(search.best_h() or 0)

    def towards_goal(self, node: int, steps: int) -> int | None:
        """A GGD-limited expansion from ``node``; marks the node when it brings nothing."""
        out = self.expand(self.to_goal, node, self.gd_goal, steps)
        if out is None:
            return None
        state, moves, h = out
        added = None
        if h < self.tree.dist[node]:
            added = self.tree.add(state, node, moves, h)
        if added is None:
            self.tree.feasible[node] = 0
        return added

    def towards_random(self) -> int | None:
        self.random_configuration()
        node, d = self.nearest()
        if node < 0:
            return None
        out = self.expand(self.to_config, node, self.cfg, EXPAND_STEPS)
        if out is None:
            return None
        state, moves, h = out
        if h >= d or not moves:
            return None
        done, dist = self.goal_distance(state)
        if done:
            self.solution = self.tree.path(node) + moves
            return None
        if dist < 0:  # cannot lead to X any more
            return None
        return self.tree.add(state, node, moves, dist)

    def megabytes(self) -> float:
        def nb(x) -> int:
            return sum(v.nbytes for v in x if isinstance(v, np.ndarray))

        searches = sum(nb(s.D) for s in (self.to_goal, self.to_config))
        return self.tree.megabytes() + (searches + nb(self.P) + nb(self.W) + nb(self.C) + nb(self.cfg)) / 2**20

    # -- the loop --------------------------------------------------------------------------------
    def solve(self, limits: Limits) -> Result:
        done, h = self.goal_distance(self.a.initial_state())
        if done:
            return Result("solved", "", nodes=1, peak_mb=self.megabytes())
        if h < 0:
            return Result("infeasible", nodes=1, peak_mb=self.megabytes(),
                          reason="the start cannot lead to the target (h_GD pruning)")
        self.tree.add(self.a.initial_state(), -1, "", h)
        while self.solution is None:
            self.iterations += 1
            status = limits.check(self.tree.size, self.megabytes())
            if status is not None:
                return self._result(status, limits)
            limits.report(self.tree.size, self.tree.size, int(self.tree.dist[: self.tree.size].min()), "rrt")
            if self.rng.random() < GOAL_BIAS:
                new = self.towards_goal(self.tree.closest_to_goal(), GOAL_STEPS)
            else:
                new = self.towards_random()
            if new is not None and self.solution is None and self.tree.dist[new] <= NEAR_GOAL:
                self.towards_goal(new, NEAR_GOAL_STEPS)
        return self._result("solved", limits)

    def _result(self, status: str, limits: Limits) -> Result:
        """The result, the tree's nodes charged as the run's work."""
        mb = self.megabytes()
        limits.note_mb(mb)
        limits.charge(self.tree.size)
        return Result(
            status, moves=self.solution or "", nodes=self.tree.size, peak_mb=max(mb, limits.peak_mb),
            extra={"iterations": self.iterations, "tree": self.tree.size},
        )


@register("rrt", "rapidly-exploring random tree with Hausdorff cost-to-go: little memory")
def rrt(instance: Instance, limits: Limits, options: dict) -> Result:
    result = RRT(instance, seed=int(options.get("seed", 0))).solve(limits)
    maybe_shorten(instance, result, limits, options)
    return result
