"""The tilt model's objects: board, tiles, glue rules, instance (paper, Sec. II).

Plain, immutable, typed values. Coordinates: ``x`` is the column (east +1),
``y`` the row (south +1). Validation lives here so every way of building an
instance (files, generator, API) reports the same errors.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

Glue = str | None
Cell = tuple[int, int]

DIRECTIONS = "NESW"
#: (dx, dy) per direction.
VECTORS: dict[str, Cell] = {"N": (0, -1), "E": (1, 0), "S": (0, 1), "W": (-1, 0)}


class InstanceError(ValueError):
    """An instance that breaks a rule of the model; names the field and problem."""

    def __init__(self, field: str, problem: str):
        super().__init__(f"{field}: {problem}")
        self.field = field
        self.problem = problem


@dataclass(frozen=True, eq=False)
class Board:
    """A ``width x height`` grid; ``blocked[y, x]`` is True for blocked cells."""

    width: int
    height: int
    blocked: np.ndarray

    def __post_init__(self) -> None:
        if not (isinstance(self.width, int) and isinstance(self.height, int)):
            raise InstanceError("board", "width and height must be integers")
        if self.width < 1 or self.height < 1:
            raise InstanceError("board", f"size {self.width}x{self.height} must be at least 1x1")
        blocked = np.asarray(self.blocked, dtype=bool)
        if blocked.shape != (self.height, self.width):
            raise InstanceError(
                "board.blocked",
                f"shape {blocked.shape} does not match height x width ({self.height}, {self.width})",
            )
        blocked = blocked.copy()
        blocked.setflags(write=False)
        object.__setattr__(self, "blocked", blocked)

    @classmethod
    def open(cls, width: int, height: int) -> "Board":
        """A board without blocked cells."""
        return cls(width, height, np.zeros((height, width), dtype=bool))

    def inside(self, x: int, y: int) -> bool:
        return 0 <= x < self.width and 0 <= y < self.height

    def is_open(self, x: int, y: int) -> bool:
        """True for a cell on the board that is not blocked."""
        return self.inside(x, y) and not self.blocked[y, x]

    def open_cells(self) -> list[Cell]:
        ys, xs = np.nonzero(~self.blocked)
        return list(zip(xs.tolist(), ys.tolist()))

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, Board)
            and (self.width, self.height) == (other.width, other.height)
            and bool(np.array_equal(self.blocked, other.blocked))
        )

    def __hash__(self) -> int:
        return hash((self.width, self.height, self.blocked.tobytes()))


@dataclass(frozen=True)
class GlueRules:
    """Which glue labels stick: a symmetric set of pairs, optionally reflexive.

    ``null`` (None) never sticks. With ``reflexive`` every non-null label also
    sticks to itself without a listed pair.
    """

    pairs: frozenset[frozenset[str]] = frozenset()
    reflexive: bool = False

    @classmethod
    def of(cls, pairs: Iterable[Sequence[str]], reflexive: bool = False) -> "GlueRules":
        out = set()
        for i, pair in enumerate(pairs):
            if len(pair) != 2 or not all(isinstance(g, str) for g in pair):
                raise InstanceError(f"glue_rules[{i}]", "a rule is a pair of two glue labels")
            out.add(frozenset(pair))
        return cls(frozenset(out), reflexive)

    def sticks(self, a: Glue, b: Glue) -> bool:
        if a is None or b is None:
            return False
        if a == b and self.reflexive:
            return True
        return frozenset((a, b)) in self.pairs

    def sorted_pairs(self) -> list[list[str]]:
        """Pairs as sorted lists, in a stable order (for files)."""
        return sorted(sorted(p) if len(p) == 2 else [next(iter(p))] * 2 for p in self.pairs)


@dataclass(frozen=True)
class Tile:
    """A unit tile at ``(x, y)`` with glues on its N, E, S, W edges."""

    x: int
    y: int
    glues: tuple[Glue, Glue, Glue, Glue] = (None, None, None, None)
    fixed: bool = False
    color: str | None = None

    @property
    def cell(self) -> Cell:
        return (self.x, self.y)

    @property
    def kind(self) -> tuple:
        """Tiles of equal kind are interchangeable in a configuration."""
        return (self.glues, self.fixed)


@dataclass(frozen=True, eq=False)
class Instance:
    """A board with tiles, glue rules and a target shape X at a target place.

    Validated on construction (:func:`validate`): bad fields raise
    :class:`InstanceError` naming the field and the problem.
    A notebook shows an instance as its board's picture (the display hook is
    attached by :mod:`tiltcore.render.notebook`; this module draws nothing).

    Parameters
    ----------
    board : Board
        The grid: ``width x height`` cells, each open or blocked.
    tiles : tuple of Tile
        Positions and edge glues ``(N, E, S, W)``; at most one is the fixed seed.
    glue_rules : GlueRules
        Which label pairs stick (symmetric; reflexive when equal labels stick).
    target : tuple of (x, y)
        The cells of the target polyomino X, where it must stand.
    name : str, optional
        A label carried by both file formats.
    target_tiles : tuple of Tile
        The glues and colours the reference format stores with the target
        (informational only).
    meta : dict
        Generator parameters and anything else a file carried along.
    """

    board: Board
    tiles: tuple[Tile, ...]
    glue_rules: GlueRules
    target: tuple[Cell, ...]
    name: str | None = None
    target_tiles: tuple[Tile, ...] = ()
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "tiles", tuple(self.tiles))
        object.__setattr__(self, "target", tuple(tuple(c) for c in self.target))
        validate(self)

    @property
    def seed(self) -> Tile | None:
        """The fixed seed tile, if the instance has one."""
        return next((t for t in self.tiles if t.fixed), None)

    @property
    def has_seed(self) -> bool:
        return any(t.fixed for t in self.tiles)

    @property
    def target_set(self) -> frozenset[Cell]:
        return frozenset(self.target)

    @property
    def extra_tiles(self) -> int:
        return len(self.tiles) - len(self.target)

    def with_positions(self, xy: Sequence[Cell]) -> "Instance":
        """The same instance with tiles moved to ``xy`` (in tile order)."""
        tiles = tuple(
            Tile(int(x), int(y), t.glues, t.fixed, t.color) for t, (x, y) in zip(self.tiles, xy)
        )
        return Instance(self.board, tiles, self.glue_rules, self.target, self.name, self.target_tiles, dict(self.meta))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Instance) and (
            self.board,
            self.tiles,
            self.glue_rules,
            self.target_set,
        ) == (other.board, other.tiles, other.glue_rules, other.target_set)

    def __hash__(self) -> int:
        return hash((self.board, self.tiles, self.glue_rules, self.target_set))


def is_connected(cells: Iterable[Cell]) -> bool:
    """True if the cells form one 4-connected set (an empty set is not)."""
    cells = set(cells)
    if not cells:
        return False
    start = next(iter(cells))
    seen = {start}
    todo = deque([start])
    while todo:
        x, y = todo.popleft()
        for dx, dy in VECTORS.values():
            n = (x + dx, y + dy)
            if n in cells and n not in seen:
                seen.add(n)
                todo.append(n)
    return len(seen) == len(cells)


def validate(inst: Instance) -> None:
    """Raise InstanceError for the first rule of the model the instance breaks."""
    board = inst.board
    seen: dict[Cell, int] = {}
    for i, t in enumerate(inst.tiles):
        where = f"tiles[{i}]"
        if not (isinstance(t.x, int) and isinstance(t.y, int)):
            raise InstanceError(where, "x and y must be integers")
        if len(t.glues) != 4:
            raise InstanceError(f"{where}.glues", "a tile has exactly four glues (N, E, S, W)")
        for g in t.glues:
            if g is not None and not isinstance(g, str):
                raise InstanceError(f"{where}.glues", f"glue {g!r} is neither a label nor null")
        if not board.inside(t.x, t.y):
            raise InstanceError(where, f"position ({t.x}, {t.y}) is off the {board.width}x{board.height} board")
        if board.blocked[t.y, t.x]:
            raise InstanceError(where, f"position ({t.x}, {t.y}) is a blocked cell")
        if t.cell in seen:
            raise InstanceError(where, f"position ({t.x}, {t.y}) overlaps tiles[{seen[t.cell]}]")
        seen[t.cell] = i
    if not inst.target:
        raise InstanceError("target", "the target shape has no cells")
    if len(set(inst.target)) != len(inst.target):
        raise InstanceError("target", "the target lists a cell twice")
    for x, y in inst.target:
        if not board.inside(x, y):
            raise InstanceError("target", f"cell ({x}, {y}) is off the {board.width}x{board.height} board")
        if board.blocked[y, x]:
            raise InstanceError("target", f"cell ({x}, {y}) is a blocked cell")
    if not is_connected(inst.target):
        raise InstanceError("target", "the target cells are not connected")
    target = inst.target_set
    for i, t in enumerate(inst.tiles):
        if t.fixed and t.cell not in target:
            raise InstanceError(f"tiles[{i}]", f"the seed at ({t.x}, {t.y}) lies outside the target")
