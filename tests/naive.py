"""A deliberately slow, obviously correct tilt simulator for the tests.

Written from the rules in DESIGN.md alone, on plain Python sets and lists,
without anything from ``tiltcore.engine``. It keeps the bonds as an explicit
set of tile pairs (bonds are permanent), derives polyominoes from them, and
decides which polyominoes are blocked by repeating the rule until nothing
changes. The fast simulator must agree with it on every step.
"""

from __future__ import annotations

from dataclasses import dataclass, field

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

    def assembled(self, target) -> bool:
        target = set(map(tuple, target))
        return any({self.pos[i] for i in g} == target for g in self.polyominoes())
