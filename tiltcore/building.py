"""Building orders for incremental construction (paper, Sec. III-B.4).

A *tiling* gives every cell of the target X a tile kind, using no kind more
often than there are tiles of it, such that all tiles of X bond into one
polyomino. A *deconstruction order* removes the tiles one at a time such
that each removal leaves a glue-connected rest and the removed tile has a
path out of X's enclosing rectangle that neither tiles nor glues which
would catch it block; its reverse is a candidate *building order*.

Both are enumerated lazily. The constructible subsets of X (those from
which the whole of X can still be built) are memoised as bit masks, so a
planner can walk building orders prefix by prefix and, when a step fails,
try the next cell for that prefix instead of the next whole order.
"""

from __future__ import annotations

import random
from collections import Counter
from collections.abc import Callable, Iterator, Mapping, Sequence

import numpy as np

from .engine.orders import MAX_TILES, Deconstructor
from .model import VECTORS, Cell, Glue, GlueRules, Instance

Glues = tuple[Glue, Glue, Glue, Glue]
#: Direction index (N, E, S, W) -> (dx, dy); opposite edge of each.
STEPS: tuple[Cell, ...] = tuple(VECTORS.values())
OPPOSITE = (2, 3, 0, 1)
#: Checks a search down from X may make along the last way down before the usual search runs.
WARM_CHECKS = 2_000
#: Checks one search down from X may make before it counts as failed, and for targets of
#: LARGE_ORDERS tiles or more: there nearly every search that runs that far never gets down
#: (p4: 1 of 169 such searches of a 60-tile target found a way, within 20,000 checks), and the
#: searches that failed at 200,000 took most of the planning time (35 of 60 s).
ORDER_CHECKS = 200_000
LARGE_ORDER_CHECKS = 20_000
LARGE_ORDERS = 40


class OutOfDraws(Exception):
    """A tiling search used up its budget of assignments (see :func:`tilings`)."""


#: Says whether the caller's time limit is over (Limits.past_deadline): building reads no clock itself.
Expired = Callable[[], bool]


def _check_expired(expired: Expired | None) -> None:
    if expired is not None and expired():
        raise TimeoutError("building orders: out of time")


def tilings(
    cells: Sequence[Cell],
    kinds: Sequence[Glues],
    counts: Sequence[int],
    rules: GlueRules,
    fixed: Mapping[Cell, int] | None = None,
    prefer: Callable[[Cell], Sequence[int]] | None = None,
    expired: Expired | None = None,
    budget: list[int] | None = None,
) -> Iterator[dict[Cell, int]]:
    """Every assignment ``cell -> kind index`` of X whose tiles all bond, one at a time.

    ``counts[k]`` tiles of kind ``kinds[k]`` are available; ``fixed`` presets
    cells (the seed's). ``prefer(cell)`` orders the kinds tried for a cell
    (and may leave out kinds that can never be there).
    Raises TimeoutError once ``expired()`` says the time limit is over, so a
    caller can tell an exhausted enumeration from an interrupted one, and
    :class:`OutOfDraws` once ``budget[0]`` assignments have been tried.
    """
    cells = list(cells)
    n = len(cells)
    fixed = dict(fixed or {})
    index = {c: i for i, c in enumerate(cells)}
    nk = len(kinds)
    # stick[a][b][d]: kind a with kind b as its neighbour in direction d bonds
    stick = [[[rules.sticks(kinds[a][d], kinds[b][OPPOSITE[d]]) for d in range(4)] for b in range(nk)] for a in range(nk)]
    nbrs = [[(index.get((x + dx, y + dy)), d) for d, (dx, dy) in enumerate(STEPS)] for x, y in cells]
    nbrs = [[(j, d) for j, d in row if j is not None] for row in nbrs]
    root = index[next(iter(fixed))] if fixed else 0
    order = [root]
    seen = {root}
    for i in order:  # breadth-first from the root, so each cell touches an earlier one
        for j, _ in nbrs[i]:
            if j not in seen:
                seen.add(j)
                order.append(j)
    if len(order) != n:
        return  # X is not connected: no polyomino covers it
    left = list(counts)
    assign = [-1] * n
    for c, k in fixed.items():
        assign[index[c]] = k
        left[k] -= 1
    if any(v < 0 for v in left):
        return
    options = [list(prefer(c)) if prefer else list(range(nk)) for c in cells]

    def possible() -> bool:
        """Could the unassigned cells still join everything into one polyomino?"""
        start = order[0]
        reach = {start}
        todo = [start]
        while todo:
            i = todo.pop()
            for j, d in nbrs[i]:
                if j in reach:
                    continue
                a, b = assign[i], assign[j]
                if a < 0 or b < 0 or stick[a][b][d]:
                    reach.add(j)
                    todo.append(j)
        return len(reach) == n

    def place(depth: int) -> Iterator[dict[Cell, int]]:
        _check_expired(expired)
        if budget is not None:
            budget[0] -= 1
            if budget[0] < 0:
                raise OutOfDraws
        if depth == n:
            yield {cells[i]: assign[i] for i in range(n)}
            return
        i = order[depth]
        if assign[i] >= 0:  # preset
            if possible():
                yield from place(depth + 1)
            return
        for k in options[i]:
            if left[k] <= 0:
                continue
            assign[i] = k
            left[k] -= 1
            if possible():
                yield from place(depth + 1)
            left[k] += 1
            assign[i] = -1

    if n == 1 or possible():
        yield from place(0)


def drawn_tilings(
    cells: Sequence[Cell],
    kinds: Sequence[Glues],
    counts: Sequence[int],
    rules: GlueRules,
    fixed: Mapping[Cell, int] | None = None,
    prefer: Callable[[Cell], Sequence[int]] | None = None,
    expired: Expired | None = None,
    seed: int = 0,
    patience: int = 8,
    draw_nodes: int = 20_000,
) -> Iterator[dict[Cell, int]]:
    """Tilings of X (as :func:`tilings`), the likely ones first, each once.

    First the tiling that takes each cell's preferred kind; then tilings
    drawn at random (a search that tries each cell's kinds in a random
    order and stops at its first tiling, ``draw_nodes`` assignments at
    most), so consecutive tilings differ everywhere instead of in their
    last cells; after ``patience`` draws in a row that bring nothing new
    (the tilings are few), every tiling not yet given, in order. The
    first search is complete, so an empty result still means no tiling.
    """
    cells = list(cells)
    nk = len(kinds)
    rng = random.Random(seed)
    base = (lambda c: list(prefer(c))) if prefer else (lambda c: list(range(nk)))
    seen: set[tuple[int, ...]] = set()

    def key(t: dict[Cell, int]) -> tuple[int, ...]:
        return tuple(t[c] for c in cells)

    first = next(tilings(cells, kinds, counts, rules, fixed, prefer, expired), None)
    if first is None:
        return
    seen.add(key(first))
    yield first
    misses = 0
    options = {c: base(c) for c in cells}
    while misses < patience:
        shuffled = {c: rng.sample(v, len(v)) for c, v in options.items()}
        try:
            t = next(tilings(cells, kinds, counts, rules, fixed, shuffled.__getitem__, expired, [draw_nodes]), None)
        except OutOfDraws:
            misses += 1
            continue
        if t is None or key(t) in seen:
            misses += 1
            continue
        misses = 0
        seen.add(key(t))
        yield t
    for t in tilings(cells, kinds, counts, rules, fixed, prefer, expired):
        if key(t) not in seen:
            yield t


class BuildingOrders:
    """The building orders of one tiling (Sec. III-B.4), explored lazily.

    ``tiling`` maps each cell of X to its tile's glues. With ``seed`` (a cell)
    the seed is built first and never removed before the rest; ``walls``
    (a predicate on cells) then also blocks escape paths, as the seed fixes
    where on the board the polyomino grows. Subsets of X are bit masks over
    :attr:`cells`. With ``pairs``, two tiles may also join in one step where
    neither order of the two works alone (one waits on its cell, the other
    then links it): a tile sealed into a pocket by glues is built so.
    """

    def __init__(
        self,
        tiling: Mapping[Cell, Glues],
        rules: GlueRules,
        seed: Cell | None = None,
        walls: Callable[[Cell], bool] | None = None,
        expired: Expired | None = None,
        pairs: bool = False,
    ):
        self.cells: list[Cell] = sorted(tiling)
        self.pairs = pairs
        self.index = {c: i for i, c in enumerate(self.cells)}
        self.glues = [tiling[c] for c in self.cells]
        self.rules = rules
        self.seed = self.index[seed] if seed is not None else None
        self.walls = walls
        self.expired = expired
        n = len(self.cells)
        self.full = (1 << n) - 1
        self.bonded = [0] * n  # bit mask of the neighbours each tile bonds with
        for i, (x, y) in enumerate(self.cells):
            for d, (dx, dy) in enumerate(STEPS):
                j = self.index.get((x + dx, y + dy))
                if j is not None and rules.sticks(self.glues[i][d], self.glues[j][OPPOSITE[d]]):
                    self.bonded[i] |= 1 << j
        xs = [c[0] for c in self.cells]
        ys = [c[1] for c in self.cells]
        self.box = (min(xs) - 1, min(ys) - 1, max(xs) + 1, max(ys) + 1)  # X's rectangle grown by one
        self._completable: dict[int, bool] = {self.full: True}
        self._removable: dict[tuple[int, int], bool] = {}
        self._fast: Deconstructor | None = None
        if 1 <= n <= MAX_TILES:
            self._fast = Deconstructor(self.cells, self.bonded, self._catch_table(), walls, self.seed)
            self._whole = self.connected(self.full)
        #: Checks one search down from X may make before it counts as failed.
        self.budget = ORDER_CHECKS if n < LARGE_ORDERS else LARGE_ORDER_CHECKS
        #: Tiles in the order the last search that got down removed them (see :meth:`_down_to`).
        self._last_removed: list[int] = []

    def _catch_table(self) -> np.ndarray:
        """``out[i, j, d]``: tile j's glue on side d would catch tile i (which faces it with side d+2)."""
        labels = sorted({g for gl in self.glues for g in gl if g is not None})
        ids = {g: k + 1 for k, g in enumerate(labels)}  # 0 is no glue
        stick = np.zeros((len(labels) + 1, len(labels) + 1), bool)
        for a in labels:
            for b in labels:
                stick[ids[a], ids[b]] = self.rules.sticks(a, b)
        g = np.array([[ids.get(x, 0) if x is not None else 0 for x in gl] for gl in self.glues], np.int64)
        g = g.reshape(len(self.glues), 4)
        facing = g[:, list(OPPOSITE)]  # tile i's side that faces side d of a neighbour
        return stick[g[None, :, :], facing[:, None, :]]

    # -- the two conditions of a removal ----------------------------------------------
    def connected(self, mask: int) -> bool:
        """True if the tiles in ``mask`` form one glue-connected polyomino."""
        if mask == 0:
            return False
        low = mask & -mask
        reach = low
        frontier = low
        while frontier:
            i = frontier.bit_length() - 1
            frontier &= ~(1 << i)
            new = self.bonded[i] & mask & ~reach
            reach |= new
            frontier |= new
        return reach == mask

    def escapes(self, rest: int, i: int) -> bool:
        """True if tile ``i`` can leave the rectangle around X with the tiles ``rest`` in place.

        Cells of the rest block the path, and so do cells next to a rest tile
        whose facing glue would catch tile ``i`` (its start cell excepted).
        """
        if self._fast is not None:
            return self._fast.escapes(rest, i)
        taken = {self.cells[j] for j in range(len(self.cells)) if rest >> j & 1}
        glue = self.glues[i]
        catching = set()
        for j in range(len(self.cells)):
            if not rest >> j & 1:
                continue
            x, y = self.cells[j]
            for d, (dx, dy) in enumerate(STEPS):
                if self.rules.sticks(self.glues[j][d], glue[OPPOSITE[d]]):
                    catching.add((x + dx, y + dy))
        x0, y0, x1, y1 = self.box
        start = self.cells[i]
        seen = {start}
        todo = [start]
        while todo:
            x, y = todo.pop()
            for dx, dy in STEPS:
                c = (x + dx, y + dy)
                if c in seen or c in taken or c in catching or (self.walls is not None and self.walls(c)):
                    continue
                if not (x0 <= c[0] <= x1 and y0 <= c[1] <= y1):
                    return True
                seen.add(c)
                todo.append(c)
        return False

    def removable(self, mask: int, i: int) -> bool:
        """Can tile ``i`` be the next one removed from the tiles in ``mask``?"""
        key = (mask, i)
        hit = self._removable.get(key)
        if hit is None:
            rest = mask & ~(1 << i)
            if self._fast is not None:
                hit = self._fast.removable(mask, i)
            elif rest == 0:
                hit = self.seed is None or self.seed == i
            elif self.seed == i:
                hit = False
            else:
                hit = self.connected(rest) and self.escapes(rest, i)
            self._removable[key] = hit
        return hit

    def removable_pair(self, mask: int, i: int, j: int) -> bool:
        """Can tiles ``i`` and ``j`` leave ``mask`` together (each escaping the rest)?"""
        key = (mask, i, j)
        hit = self._removable.get(key)
        if hit is None:
            rest = mask & ~(1 << i) & ~(1 << j)
            if self._fast is not None:
                hit = self.bonded[i] >> j & 1 == 1 and self._fast.pair_removable(mask, i, j)
            else:
                hit = (
                rest != 0 and self.seed not in (i, j) and self.connected(rest)
                and self.escapes(rest, i) and self.escapes(rest, j)
            )
            self._removable[key] = hit
        return hit

    # -- building orders ------------------------------------------------------------------
    def completable(self, mask: int) -> bool:
        """True if X can be built up from the tiles in ``mask`` (X deconstructs down to them).

        Up to 63 tiles, a compiled depth-first search removes tiles from X
        until ``mask`` is left (engine/orders.py); a search past
        :attr:`budget` checks counts as failed, which only hides orders.
        """
        hit = self._completable.get(mask)
        if hit is None:
            _check_expired(self.expired)
            if self._fast is not None:
                hit = self._down_to(mask)
            else:
                hit = any(self.completable(mask | self.bits(g)) for g in self._grow(mask))
            self._completable[mask] = hit
        return hit

    def priorities(self, keep: int) -> np.ndarray:
        """Tiles in the order a search down to ``keep`` tries to remove them.

        Farthest from ``keep`` (in steps between X's cells) first, so X is
        peeled from the outside in and each removal leaves the others'
        ways out open.
        """
        n = len(self.cells)
        dist = [-1] * n
        todo = [i for i in range(n) if keep >> i & 1]
        for i in todo:
            dist[i] = 0
        for i in todo:
            x, y = self.cells[i]
            for dx, dy in STEPS:
                j = self.index.get((x + dx, y + dy))
                if j is not None and dist[j] < 0:
                    dist[j] = dist[i] + 1
                    todo.append(j)
        return np.array(sorted(range(n), key=lambda i: (-dist[i], i)), np.int64)

    def _down_to(self, mask: int) -> bool:
        if not self._whole:
            return False
        assert self._fast is not None
        code, removals = 0, []
        if self._last_removed:
            # the last way down, less the tiles now kept, is a way down most often: tried first, cheaply
            first = [i for i in self._last_removed if not mask >> i & 1]
            taken = set(first)
            prio = np.array(first + [i for i in range(len(self.cells)) if i not in taken], np.int64)
            code, removals = self._fast.down_to(mask, prio, WARM_CHECKS, self.pairs)
        if code != 1:
            code, removals = self._fast.down_to(mask, self.priorities(mask), self.budget, self.pairs)
        if code != 1:
            return False
        self._last_removed = [i for group in removals for i in group]
        cur = self.full
        for group in removals:  # every set on the way down is completable too
            cur &= ~self.bits(group)
            self._completable[cur] = True
        return True

    @staticmethod
    def bits(group: tuple[int, ...]) -> int:
        out = 0
        for i in group:
            out |= 1 << i
        return out

    def _grow(self, mask: int) -> list[tuple[int, ...]]:
        """Cells (or pairs) whose addition to ``mask`` is a valid reverse removal."""
        out: list[tuple[int, ...]] = []
        touching = 0
        for j in range(len(self.cells)):
            if mask >> j & 1:
                touching |= self.bonded[j]
        touching &= ~mask
        for i in range(len(self.cells)):
            if touching >> i & 1 and self.removable(mask | 1 << i, i):
                out.append((i,))
        if self.pairs:
            for i in range(len(self.cells)):
                if not touching >> i & 1:
                    continue
                for j in range(len(self.cells)):
                    if j == i or mask >> j & 1 or not self.bonded[i] >> j & 1:
                        continue
                    both = mask | 1 << i | 1 << j
                    if self.removable(mask | 1 << i, i) and self.removable(both, j):
                        continue  # one after the other works
                    if self.removable_pair(both, i, j):
                        out.append((i, j))
        return out

    def starts(self) -> list[int]:
        """Cells a building order can begin with (the seed when there is one)."""
        first = [self.seed] if self.seed is not None else range(len(self.cells))
        return [i for i in first if self.removable(1 << i, i) and self.completable(1 << i)]

    def extensions(self, mask: int) -> list[tuple[int, ...]]:
        """Cells (1-tuples, or pairs with ``pairs``) that may come next after ``mask`` on some order."""
        return [g for g in self._grow(mask) if self.completable(mask | self.bits(g))]

    def orders(self) -> Iterator[list[Cell]]:
        """Every building order of the tiling, as lists of cells, lazily (pairs flattened)."""

        def walk(mask: int, prefix: list[int]) -> Iterator[list[Cell]]:
            if mask == self.full:
                yield [self.cells[i] for i in prefix]
                return
            for g in self.extensions(mask):
                yield from walk(mask | self.bits(g), prefix + list(g))

        for s in self.starts():
            yield from walk(1 << s, [s])


def instance_kinds(instance: Instance) -> tuple[list[tuple[Glues, bool]], list[int]]:
    """The tile kinds of an instance (glues, fixed) and how many tiles each has."""
    count = Counter(t.kind for t in instance.tiles)
    kinds = sorted(count, key=lambda k: (not k[1], tuple("" if g is None else g for g in k[0])))
    return kinds, [count[k] for k in kinds]


def building_orders(instance: Instance, expired: Expired | None = None) -> Iterator[tuple[dict[Cell, Glues], list[Cell]]]:
    """Candidate building orders of an instance's target: ``(tiling, order)`` pairs, lazily.

    Tilings use the instance's tiles (the seed on its own cell); for each
    tiling its building orders follow, then the next tiling's.
    """
    kinds, counts = instance_kinds(instance)
    seed = instance.seed
    fixed = {seed.cell: kinds.index(seed.kind)} if seed else None
    walls = (lambda c: not instance.board.is_open(*c)) if seed else None
    for tiling in tilings(instance.target, [k[0] for k in kinds], counts, instance.glue_rules, fixed, expired=expired):
        glues = {c: kinds[k][0] for c, k in tiling.items()}
        orders = BuildingOrders(glues, instance.glue_rules, seed.cell if seed else None, walls, expired)
        for order in orders.orders():
            yield glues, order
