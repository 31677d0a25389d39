"""A deliberately slow, obviously correct tilt simulator for the tests.

Written from the rules in DESIGN.md alone, on plain Python sets and lists,
without anything from ``tiltcore.engine``. It keeps the bonds as an explicit
set of tile pairs (bonds are permanent), derives polyominoes from them, and
decides which polyominoes are blocked by repeating the rule until nothing
changes. The fast simulator must agree with it on every step.

Below the simulator: the shortest plan by exhaustive search, and plain
versions of what the heuristics and goals compute (distance maps, the target
area, Hausdorff distances, the whole state graph of a small instance with
every state's true distance to the goal), so the compiled kernels can be
checked against them.
"""

from __future__ import annotations

import fcntl
import functools
import hashlib
import json
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

from tiltcore import formats
from tiltcore.model import Instance

VEC = {"N": (0, -1), "E": (1, 0), "S": (0, 1), "W": (-1, 0)}
#: For a neighbour at (dx, dy): index of my glue facing it, index of its glue facing me.
FACING = {(0, -1): (0, 2), (1, 0): (1, 3), (0, 1): (2, 0), (-1, 0): (3, 1)}


@dataclass
class NaiveSim:
    width: int
    height: int
    walls: set[tuple[int, int]]
    glues: list[tuple]
    fixed: list[bool]
    pairs: set[frozenset]
    reflexive: bool
    pos: list[tuple[int, int]]
    bonds: set[frozenset] = field(default_factory=set)

    @classmethod
    def from_instance(cls, inst: Instance) -> "NaiveSim":
        b = inst.board
        walls = {(x, y) for y in range(b.height) for x in range(b.width) if b.blocked[y][x]}
        sim = cls(
            b.width, b.height, walls,
            [t.glues for t in inst.tiles], [t.fixed for t in inst.tiles],
            set(inst.glue_rules.pairs), inst.glue_rules.reflexive,
            [(t.x, t.y) for t in inst.tiles],
        )
        sim.activate()
        return sim

    # -- rules ---------------------------------------------------------------
    def sticks(self, a, b) -> bool:
        if a is None or b is None:
            return False
        if self.reflexive and a == b:
            return True
        return frozenset((a, b)) in self.pairs

    def free(self, cell) -> bool:
        x, y = cell
        return 0 <= x < self.width and 0 <= y < self.height and cell not in self.walls

    def tile_at(self) -> dict:
        return {p: i for i, p in enumerate(self.pos)}

    def could_bond(self, i: int, j: int) -> bool:
        """Tiles i and j stand side by side and their facing glues stick."""
        d = (self.pos[j][0] - self.pos[i][0], self.pos[j][1] - self.pos[i][1])
        if d not in FACING:
            return False
        ei, ej = FACING[d]
        return self.sticks(self.glues[i][ei], self.glues[j][ej])

    def activate(self) -> None:
        """Bond every pair of adjacent tiles whose facing glues stick.

        With a seed, only bonds that join the seed's polyomino form; repeated
        until no new tile joins.
        """
        n = len(self.pos)
        if not any(self.fixed):
            for i in range(n):
                for j in range(i + 1, n):
                    if self.could_bond(i, j):
                        self.bonds.add(frozenset((i, j)))
            return
        grown = True
        while grown:
            grown = False
            group = self.component_of(next(i for i in range(n) if self.fixed[i]))
            for i in group:
                for j in range(n):
                    if j not in group and self.could_bond(i, j):
                        self.bonds.add(frozenset((i, j)))
                        grown = True
        for i in group:
            for j in group:
                if i < j and self.could_bond(i, j):
                    self.bonds.add(frozenset((i, j)))

    def component_of(self, i: int) -> set[int]:
        seen = {i}
        todo = [i]
        while todo:
            t = todo.pop()
            for b in self.bonds:
                if t in b:
                    (u,) = b - {t}
                    if u not in seen:
                        seen.add(u)
                        todo.append(u)
        return seen

    def polyominoes(self) -> list[list[int]]:
        """Bonded groups as sorted lists of tile indices, the list sorted."""
        left = set(range(len(self.pos)))
        out = []
        while left:
            group = self.component_of(min(left))
            left -= group
            out.append(sorted(group))
        return sorted(out)

    # -- moves ---------------------------------------------------------------
    def step(self, move: str) -> bool:
        """Move every polyomino one cell unless blocked; bond; report whether anything moved."""
        dx, dy = VEC[move]
        groups = [set(g) for g in self.polyominoes()]
        group_of = {i: k for k, g in enumerate(groups) for i in g}
        at = self.tile_at()
        blocked: set[int] = set()
        changed = True
        while changed:
            changed = False
            for k, g in enumerate(groups):
                if k in blocked:
                    continue
                for i in g:
                    x, y = self.pos[i]
                    ahead = (x + dx, y + dy)
                    if (
                        self.fixed[i]
                        or not self.free(ahead)
                        or (ahead in at and group_of[at[ahead]] != k and group_of[at[ahead]] in blocked)
                    ):
                        blocked.add(k)
                        changed = True
                        break
        moved = False
        for k, g in enumerate(groups):
            if k not in blocked:
                moved = True
                for i in g:
                    x, y = self.pos[i]
                    self.pos[i] = (x + dx, y + dy)
        if moved:
            self.activate()
        return moved

    def tilt(self, move: str) -> bool:
        """Steps in one direction until nothing moves."""
        moved = False
        for _ in range(self.width * self.height + 1):
            if not self.step(move):
                return moved
            moved = True
        raise AssertionError("a full tilt did not come to rest")

    def after(self, move: str) -> "NaiveSim | None":
        """A copy of this board one step ``move`` later; None if nothing moves."""
        nxt = NaiveSim(self.width, self.height, self.walls, self.glues, self.fixed, self.pairs, self.reflexive,
                       list(self.pos), set(self.bonds))
        return nxt if nxt.step(move) else None

    def key(self) -> tuple:
        """The configuration: where every tile stands and which pairs are bonded."""
        return tuple(self.pos), frozenset(self.bonds)

    def assembled(self, target) -> bool:
        target = set(map(tuple, target))
        return any({self.pos[i] for i in g} == target for g in self.polyominoes())


# -- the shortest plan, by exhaustive search ----------------------------------

#: Where the test worker processes of one run share the optima they found (see ``share_optima``).
_shared: Path | None = None


def share_optima(folder: Path | None) -> None:
    """Keep the optima :func:`brute_force` finds in ``folder`` too, for the other worker processes
    of the same test run: the infeasible tiny instances take seconds each to search through."""
    global _shared
    _shared = folder
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)


@functools.cache
def brute_force(inst: Instance, limit: int = 200_000) -> int | None:
    """Shortest plan length by exhaustive search, None if no plan exists.

    Kept per instance (instances compare by identity), since several test
    modules check the planners against the same tiny instances.
    """
    if _shared is None:
        return _shortest(inst, limit)
    key = hashlib.sha256(formats.dumps(inst).encode()).hexdigest()[:24]
    with open(_shared / f"{key}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # one process searches, the others wait and read
        found = _shared / f"{key}.json"
        if found.exists():
            return json.loads(found.read_text())["optimum"]
        best = _shortest(inst, limit)
        found.write_text(json.dumps({"optimum": best}))
        return best


def _shortest(inst: Instance, limit: int) -> int | None:
    start = NaiveSim.from_instance(inst)
    target = inst.target_set
    if start.assembled(target):
        return 0
    seen = {start.key()}
    todo = deque([(start, 0)])
    while todo:
        sim, depth = todo.popleft()
        for m in "NESW":
            nxt = sim.after(m)
            if nxt is None or nxt.key() in seen:
                continue
            if nxt.assembled(target):
                return depth + 1
            seen.add(nxt.key())
            todo.append((nxt, depth + 1))
        assert len(seen) < limit, "instance too large for the brute force"
    return None


# -- plain versions of the heuristics' ingredients ---------------------------------

Cell = tuple[int, int]


def random_target(rng, board, cells: list[Cell], k: int, tries: int) -> list[Cell] | None:
    """A connected target of ``k`` open cells grown from a random one in ``tries`` random steps, or None."""
    target = [rng.choice(cells)]
    for _ in range(tries):
        x, y = rng.choice(target)
        dx, dy = rng.choice([(0, 1), (1, 0), (0, -1), (-1, 0)])
        if len(target) < k and board.is_open(x + dx, y + dy) and (x + dx, y + dy) not in target:
            target.append((x + dx, y + dy))
    return target if len(target) == k else None


def distances(inst: Instance, sources, open_sources: bool = True) -> dict[Cell, int]:
    """Shortest-path steps over open cells from the nearest of ``sources``.

    ``open_sources``: the sources themselves count as open even on a wall or
    just off the board (as a destination of an incremental step may be).
    Cells not reached are absent.
    """
    board = inst.board
    out: dict[Cell, int] = {}
    todo: deque = deque()
    for c in sources:
        c = tuple(c)
        if (open_sources or board.is_open(*c)) and c not in out:
            out[c] = 0
            todo.append(c)
    while todo:
        x, y = todo.popleft()
        for dx, dy in VEC.values():
            n = (x + dx, y + dy)
            if n not in out and board.is_open(*n):
                out[n] = out[(x, y)] + 1
                todo.append(n)
    return out


def with_walls(inst: Instance, dist: dict[Cell, int]) -> dict[Cell, int]:
    """``dist`` plus every wall (or off-board cell) beside an open cell: 1 + its nearest open neighbour."""
    out = dict(dist)
    b = inst.board
    for y in range(-1, b.height + 1):
        for x in range(-1, b.width + 1):
            if b.is_open(x, y):
                continue
            near = [dist[(x + dx, y + dy)] for dx, dy in VEC.values() if b.is_open(x + dx, y + dy) and (x + dx, y + dy) in dist]
            if near:
                out[(x, y)] = min(near) + 1
    return out


def translations_into_target(inst: Instance) -> set[Cell]:
    """Offsets by which the target shape, slid over open cells only, can be moved from its place."""
    board = inst.board
    cells = list(inst.target)
    seen = {(0, 0)}
    todo = deque([(0, 0)])
    while todo:
        ox, oy = todo.popleft()
        for dx, dy in VEC.values():
            o = (ox + dx, oy + dy)
            if o not in seen and all(board.is_open(x + o[0], y + o[1]) for x, y in cells):
                seen.add(o)
                todo.append(o)
    return seen


def target_area(inst: Instance) -> set[Cell]:
    """Every cell the target shape covers at some place it can slide to (MMPT's area A)."""
    return {(x + ox, y + oy) for ox, oy in translations_into_target(inst) for x, y in inst.target}


def mmp_value(d: int, t: Cell, x: Cell) -> int:
    """h_MMP for a tile at ``t``, destination ``x`` and shortest-path distance ``d``: ceil((d - d1) / 2) + d1."""
    d1 = abs(t[0] - x[0]) + abs(t[1] - x[1])
    return -(-(d - d1) // 2) + d1


def hausdorff(inst: Instance, a: list[Cell], b: list[Cell]) -> float:
    """Hausdorff distance between two placements of the instance's tiles (in tile order).

    Distances are shortest paths over open cells between tiles of one kind;
    ``inf`` when some tile has no tile of its kind it can reach.
    """
    kinds = [t.kind for t in inst.tiles]
    worst = 0.0
    for one, other in ((a, b), (b, a)):
        for i, c in enumerate(one):
            d = distances(inst, [c], open_sources=False)
            near = [d[tuple(other[j])] for j in range(len(other)) if kinds[j] == kinds[i] and tuple(other[j]) in d]
            worst = max(worst, min(near) if near else float("inf"))
    return worst


@dataclass
class StateGraph:
    """Every configuration reachable from an instance's start by steps.

    ``states[k]`` is a configuration (tile cells in the instance's order),
    ``edges`` the pairs ``(k, k2)`` of one moving step, ``goal[k]`` the fewest
    steps from ``states[k]`` to the target assembled (None: never).
    """

    states: list[tuple[Cell, ...]]
    edges: list[tuple[int, int]]
    goal: list[int | None]


def state_graph(inst: Instance, limit: int = 20_000) -> StateGraph:
    """Explore every configuration reachable from the start (breadth first), then the distances back from the goal."""
    start = NaiveSim.from_instance(inst)
    target = inst.target_set
    index = {start.key(): 0}
    sims = [start]
    edges = []
    k = 0
    while k < len(sims):
        sim = sims[k]
        for m in "NESW":
            nxt = sim.after(m)
            if nxt is None:
                continue
            key = nxt.key()
            if key not in index:
                index[key] = len(sims)
                sims.append(nxt)
                assert len(sims) <= limit, "instance too large for the naive state graph"
            edges.append((k, index[key]))
        k += 1
    back: list[list[int]] = [[] for _ in sims]
    for u, v in edges:
        back[v].append(u)
    goal: list[int | None] = [None] * len(sims)
    todo = deque()
    for k, sim in enumerate(sims):
        if sim.assembled(target):
            goal[k] = 0
            todo.append(k)
    while todo:
        v = todo.popleft()
        for u in back[v]:
            if goal[u] is None:
                goal[u] = goal[v] + 1
                todo.append(u)
    return StateGraph([tuple(s.pos) for s in sims], edges, goal)
