"""Random instances as the paper builds them (Sec. IV-A), and its two instance sets.

An instance is drawn in this order: a board (cave or maze) whose open cells
form one 4-connected region; a random polyomino of ``target_size`` cells put
where it fits and can move; glues for its tiles and for ``extra`` more tiles,
uniform over ``glues`` labels; glue rules that let the target's tiles bond
along a spanning tree, topped up with random rules until at least half of
all label pairs stick; then the tiles on random open cells, never next to
one another, the seed (with ``fixed``) first, on its own cell of the target.

Every draw comes from one ``random.Random(seed)``, so the same parameters
and seed always give the same instance (and the same file).
"""

from __future__ import annotations

import itertools
import math
import os
import random
import zlib
from pathlib import Path
from dataclasses import replace
from typing import Iterator, Sequence

import numpy as np

from . import formats
from .geometry import largest_open_region, movable_placements
from .model import VECTORS, Board, Cell, GlueRules, Instance, Tile

GENERATOR_VERSION = 1
BOARD_TYPES = ("cave", "maze")

#: Cave boards: a cell starts alive (blocked) with this probability.
CAVE_ALIVE = 0.45
#: A dead cell is born with at least this many live neighbours out of 8.
CAVE_BIRTH = 5
#: A live cell stays alive with at least this many live neighbours.
CAVE_SURVIVE = 4
CAVE_GENERATIONS = 2
#: A cave is drawn again until its kept region holds this share of the cells.
CAVE_MIN_OPEN = 0.45
#: Maze boards: side lengths of the open rectangles added to the tree.
ROOM_SIDES = (3, 6)

#: Boards drawn before giving up on a target, a seed or the tiles.
MAX_ATTEMPTS = 100
#: Caves drawn per board before giving up on the open share.
MAX_CAVE_DRAWS = 200

#: The colour the reference generator gives every tile; set here so both
#: file formats store the same instance.
TILE_COLOR = formats.DEFAULT_COLOR

MIN_SIDE = 5
MAX_GLUES = 26

#: The paper's two instance sets (Sec. IV-C); both use cave and maze boards,
#: with and without a seed.
INSTANCE_SETS: dict[str, dict[str, tuple[int, ...]]] = {
    "instanceset1": {"target": (3, 4, 5, 6), "size": (20, 30, 40), "extra": (0, 1, 3), "glues": (1, 2, 3)},
    "instanceset2": {"target": (5, 10, 13, 15), "size": (40, 80, 120), "extra": (0, 3, 5), "glues": (1, 3, 5)},
}

_STEPS = tuple(VECTORS.values())
#: For neighbour b of a at (dx, dy): the edge of a facing b, the edge of b facing a.
_FACING = {(0, -1): (0, 2), (1, 0): (1, 3), (0, 1): (2, 0), (-1, 0): (3, 1)}


class ParameterError(ValueError):
    """Generator parameters no instance can satisfy; ``field`` names the parameter."""

    def __init__(self, field: str, problem: str):
        super().__init__(f"{field}: {problem}")
        self.field = field
        self.problem = problem


# -- boards -------------------------------------------------------------------


class Work:
    """Cells of the boards drawn so far, against an optional cap: the work of one generation,
    counted the same on any machine. Past the cap, ParameterError names what to lower."""

    def __init__(self, most: int | None = None):
        self.most = most
        self.cells = 0
        self.attempts = 0

    def charge(self, cells: int) -> None:
        self.cells += cells
        if self.most is not None and self.cells > self.most:
            # within the first board the board is too large; after it, the target and tiles found no room
            field = "size" if self.attempts == 0 else "target_size"
            raise ParameterError(field, f"drawing these boards takes more than the {self.most:,} cells of work "
                                 f"allowed here ({self.attempts} boards drawn); lower size, target_size or extra")


def cave_blocked(width: int, height: int, rng: random.Random, work: Work | None = None) -> np.ndarray:
    """A cave board as ``blocked[y, x]``: a two-generation cellular automaton.

    Live cells are blocked; outside the board counts as alive. Only the
    largest open region is kept; caves whose region is smaller than
    ``CAVE_MIN_OPEN`` of the board are drawn again.
    """
    cells = width * height
    for _ in range(MAX_CAVE_DRAWS):
        if work is not None:
            work.charge(cells)
        alive = np.array([rng.random() < CAVE_ALIVE for _ in range(cells)], dtype=bool).reshape(height, width)
        for _ in range(CAVE_GENERATIONS):
            alive = _cave_generation(alive)
        region = largest_open_region(alive)
        if region.sum() >= CAVE_MIN_OPEN * cells:
            return ~region
    raise ParameterError(
        "size",
        f"no {width}x{height} cave with an open region of {CAVE_MIN_OPEN:.0%} of the cells "
        f"in {MAX_CAVE_DRAWS} draws; use a larger board",
    )


def _cave_generation(alive: np.ndarray) -> np.ndarray:
    """One generation of the cave automaton (border alive)."""
    h, w = alive.shape
    p = np.pad(alive, 1, constant_values=True).astype(np.int8)
    n = np.zeros((h, w), dtype=np.int8)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            if dx or dy:
                n += p[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w]
    return np.where(alive, n >= CAVE_SURVIVE, n >= CAVE_BIRTH)


def maze_blocked(width: int, height: int, rng: random.Random) -> np.ndarray:
    """A maze board as ``blocked[y, x]``: a random tree of open cells plus open rectangles.

    The tree grows by randomized recursive backtracking from a random cell: a
    closed neighbour is opened (and grown from) while fewer than three of its
    eight neighbours are open, which keeps corridors one cell wide. Then
    ``int(sqrt(width * height) / 2)`` rectangles with sides of 3 to 6 cells
    are opened at random places.
    """
    pw = width + 2
    size = pw * (height + 2)
    inside = bytearray(size)
    for y in range(height):
        row = (y + 1) * pw
        inside[row + 1 : row + 1 + width] = b"\x01" * width
    open_ = bytearray(size)
    ring = (-pw - 1, -pw, -pw + 1, -1, 1, pw - 1, pw, pw + 1)
    steps = [-pw, 1, pw, -1]

    def shuffled(c: int) -> list[int]:
        out = [c + s for s in steps]
        rng.shuffle(out)
        return out

    start = (rng.randrange(height) + 1) * pw + rng.randrange(width) + 1
    open_[start] = 1
    todo = [shuffled(start)]
    while todo:
        nexts = todo[-1]
        if not nexts:
            todo.pop()
            continue
        n = nexts.pop()
        if inside[n] and not open_[n] and sum(open_[n + r] for r in ring) < 3:
            open_[n] = 1
            todo.append(shuffled(n))
    grid = np.frombuffer(bytes(open_), dtype=np.uint8).reshape(height + 2, pw)[1:-1, 1:-1]
    blocked = grid == 0
    lo, hi = ROOM_SIDES
    for _ in range(int(math.sqrt(width * height) / 2)):
        rw = min(rng.randint(lo, hi), width)
        rh = min(rng.randint(lo, hi), height)
        x0 = rng.randint(0, width - rw)
        y0 = rng.randint(0, height - rh)
        blocked[y0 : y0 + rh, x0 : x0 + rw] = False
    return ~largest_open_region(blocked)


def random_board(kind: str, size: int, rng: random.Random, work: Work | None = None) -> Board:
    """A square ``size x size`` board of the given type ("cave" or "maze"), its cells charged to ``work``."""
    if kind == "cave":
        blocked = cave_blocked(size, size, rng, work)
    else:
        if work is not None:
            work.charge(size * size)
        blocked = maze_blocked(size, size, rng)
    return Board(size, size, blocked)


# -- target and glues -----------------------------------------------------------


def random_polyomino(size: int, rng: random.Random) -> list[Cell]:
    """A random polyomino of ``size`` cells, grown one cell at a time.

    Each new cell is a random side of a random cell already in the shape.
    Cells are translated so the smallest x and y are 0; listed in growth order.
    """
    cells: list[Cell] = [(0, 0)]
    seen = {(0, 0)}
    while len(cells) < size:
        x, y = cells[rng.randrange(len(cells))]
        dx, dy = _STEPS[rng.randrange(4)]
        c = (x + dx, y + dy)
        if c not in seen:
            seen.add(c)
            cells.append(c)
    mx = min(x for x, _ in cells)
    my = min(y for _, y in cells)
    return [(x - mx, y - my) for x, y in cells]


def glue_labels(k: int) -> list[str]:
    """The first ``k`` glue labels: "A", "B", ..."""
    return [chr(ord("A") + i) for i in range(k)]


def spanning_tree(cells: list[Cell], rng: random.Random) -> list[tuple[Cell, Cell]]:
    """A random spanning tree of the 4-adjacency of ``cells`` (randomized Prim)."""
    cellset = set(cells)
    start = cells[rng.randrange(len(cells))]
    inside = {start}
    frontier = [(start, (start[0] + dx, start[1] + dy)) for dx, dy in _STEPS]
    edges = []
    while frontier:
        a, b = frontier.pop(rng.randrange(len(frontier)))
        if b not in cellset or b in inside:
            continue
        inside.add(b)
        edges.append((a, b))
        frontier.extend((b, (b[0] + dx, b[1] + dy)) for dx, dy in _STEPS)
    return edges


def glue_rules_for(
    target: list[Cell], target_glues: list[tuple], labels: list[str], rng: random.Random
) -> GlueRules:
    """Rules that bond the target along a random spanning tree, then random ones.

    Random pairs (a label with itself counts as a pair) are added until at
    least half of all ``k (k + 1) / 2`` label pairs stick, as the paper says.
    (The reference code counts each rule in both orders and draws only pairs
    of distinct labels, so its instances tend to have somewhat fewer rules.)
    """
    glue_at = dict(zip(target, target_glues))
    rules: set[frozenset[str]] = set()
    for a, b in spanning_tree(target, rng):
        ea, eb = _FACING[(b[0] - a[0], b[1] - a[1])]
        rules.add(frozenset((glue_at[a][ea], glue_at[b][eb])))
    pairs = [frozenset(p) for p in itertools.combinations_with_replacement(labels, 2)]
    need = (len(pairs) + 1) // 2
    while len(rules) < need:
        left = [p for p in pairs if p not in rules]
        rules.add(left[rng.randrange(len(left))])
    return GlueRules.of(sorted(sorted(p) if len(p) == 2 else [next(iter(p))] * 2 for p in rules))


def _random_glues(labels: list[str], rng: random.Random) -> tuple[str, str, str, str]:
    return tuple(labels[rng.randrange(len(labels))] for _ in range(4))  # type: ignore[return-value]


# -- tiles -----------------------------------------------------------------------


def place_tiles(board: Board, count: int, rng: random.Random, taken: Sequence[Cell] = ()) -> list[Cell] | None:
    """Random cells for ``count`` tiles: open, empty and with no tile on a side.

    ``taken`` are tiles already placed (the seed). Each tile is drawn
    uniformly from the cells still legal; None if the board runs out.
    """
    free = ~board.blocked.copy()
    h, w = free.shape

    def take(x: int, y: int) -> None:
        free[y, x] = False
        for dx, dy in _STEPS:
            if 0 <= x + dx < w and 0 <= y + dy < h:
                free[y + dy, x + dx] = False

    for x, y in taken:
        take(x, y)
    out: list[Cell] = []
    for _ in range(count):
        legal = np.flatnonzero(free)
        if legal.size == 0:
            return None
        c = int(legal[rng.randrange(legal.size)])
        x, y = c % w, c // w
        take(x, y)
        out.append((x, y))
    return out


# -- instances ----------------------------------------------------------------------


def instance_name(board: str, size: int, target_size: int, extra: int, glues: int, fixed: bool, seed: int) -> str:
    """The name of a generated instance, e.g. ``cave_4_20_1_2_fixed_s7``."""
    return f"{board}_{target_size}_{size}_{extra}_{glues}_{'fixed' if fixed else 'notfixed'}_s{seed}"


def _check(name: str, value: object, low: int, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ParameterError(name, f"expected an integer, got {value!r}")
    if value < low or (high is not None and value > high):
        bound = f"between {low} and {high}" if high is not None else f"at least {low}"
        raise ParameterError(name, f"{value} must be {bound}")
    return value


def check_parameters(board: str, size: int, target_size: int, extra: int, glues: int, fixed: bool, seed: int) -> None:
    """Raise ParameterError for the first parameter that no instance can satisfy."""
    if board not in BOARD_TYPES:
        raise ParameterError("board", f"expected one of {', '.join(BOARD_TYPES)}, got {board!r}")
    _check("size", size, MIN_SIDE, formats.MAX_SIDE)
    _check("target_size", target_size, 1)
    _check("extra", extra, 0)
    _check("glues", glues, 1, MAX_GLUES)
    if not isinstance(fixed, bool):
        raise ParameterError("fixed", f"expected true or false, got {fixed!r}")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ParameterError("seed", f"expected an integer, got {seed!r}")
    if target_size > size * size:
        raise ParameterError("target_size", f"a target of {target_size} cells is larger than the {size}x{size} board")
    most = (size * size + 1) // 2
    if target_size > most:
        raise ParameterError(
            "target_size", f"{target_size} tiles cannot stand apart on a {size}x{size} board (at most {most})"
        )
    if target_size + extra > most:
        raise ParameterError(
            "extra", f"{target_size + extra} tiles cannot stand apart on a {size}x{size} board (at most {most})"
        )


def generate(
    board: str = "cave",
    size: int = 20,
    target_size: int = 3,
    extra: int = 0,
    glues: int = 1,
    fixed: bool = False,
    seed: int = 0,
    name: str | None = None,
    max_cells: int | None = None,
) -> Instance:
    """A random instance drawn as in the paper (Sec. IV-A); deterministic in ``seed``.

    Parameters are checked first (ParameterError naming the parameter). A board
    on which the target finds no movable place, or the tiles no legal cells,
    is drawn again, up to ``MAX_ATTEMPTS`` times, and with ``max_cells`` for
    as long as the cells of all boards drawn stay within it (the service's
    work budget: the same instance within it, a ParameterError past it).
    """
    check_parameters(board, size, target_size, extra, glues, fixed, seed)
    rng = random.Random(seed)
    labels = glue_labels(glues)
    open_seen = 0
    work = Work(max_cells)
    for attempt in range(MAX_ATTEMPTS):
        work.attempts = attempt
        b = random_board(board, size, rng, work)
        open_seen = max(open_seen, int((~b.blocked).sum()))
        shape = random_polyomino(target_size, rng)
        spots = movable_placements(b, shape)
        if not spots:
            continue
        dx, dy = spots[rng.randrange(len(spots))]
        target = [(x + dx, y + dy) for x, y in shape]
        target_glues = [_random_glues(labels, rng) for _ in target]
        extra_glues = [_random_glues(labels, rng) for _ in range(extra)]
        rules = glue_rules_for(target, target_glues, labels, rng)
        seed_tile: Tile | None = None
        movers = list(target_glues)
        if fixed:
            i = rng.randrange(target_size)
            seed_tile = Tile(*target[i], target_glues[i], fixed=True, color=TILE_COLOR)
            movers.pop(i)
        movers += extra_glues
        cells = place_tiles(b, len(movers), rng, [seed_tile.cell] if seed_tile else [])
        if cells is None:
            continue
        tiles = ([seed_tile] if seed_tile else []) + [Tile(x, y, g, color=TILE_COLOR) for (x, y), g in zip(cells, movers)]
        meta = {
            "generator": "tiltcore.generate",
            "generator_version": GENERATOR_VERSION,
            "board_type": board,  # not "board": a reference object_hook would take it for one
            "size": size,
            "target_size": target_size,
            "extra": extra,
            "glues": glues,
            "fixed": fixed,
            "seed": seed,
        }
        return Instance(
            board=b,
            tiles=tuple(tiles),
            glue_rules=rules,
            target=tuple(target),
            name=name or instance_name(board, size, target_size, extra, glues, fixed, seed),
            target_tiles=tuple(Tile(x, y, g, color=TILE_COLOR) for (x, y), g in zip(target, target_glues)),
            meta=meta,
        )
    if target_size > open_seen:
        raise ParameterError(
            "target_size",
            f"a target of {target_size} cells is larger than the open area "
            f"({open_seen} cells at most) of the {size}x{size} {board} boards drawn",
        )
    raise ParameterError(
        "target_size",
        f"found no place for {target_size} target cells and {extra} extra tiles "
        f"on {MAX_ATTEMPTS} {size}x{size} {board} boards; use a larger board or fewer tiles",
    )


# -- the paper's instance sets --------------------------------------------------------


def set_members(name: str, per_cell: int = 5) -> Iterator[tuple[str, dict]]:
    """File names and ``generate`` arguments of an instance set, in a fixed order.

    Names read ``<board>_<target>_<size>_<extra>_<glues>_<fixed|notfixed>_<i>.json``
    with ``i`` from 1 to ``per_cell``; each seed is derived from the set and
    file name, so a member is the same whichever subset is generated.
    """
    if name not in INSTANCE_SETS:
        raise ParameterError("set", f"expected one of {', '.join(INSTANCE_SETS)}, got {name!r}")
    _check("per_cell", per_cell, 1)
    grid = INSTANCE_SETS[name]
    for board, target, size, extra, glues, fixed in itertools.product(
        BOARD_TYPES, grid["target"], grid["size"], grid["extra"], grid["glues"], (True, False)
    ):
        for i in range(1, per_cell + 1):
            stem = f"{board}_{target}_{size}_{extra}_{glues}_{'fixed' if fixed else 'notfixed'}_{i}"
            seed = zlib.crc32(f"{name}:{stem}".encode()) & 0x7FFFFFFF
            yield f"{stem}.json", {
                "board": board, "size": size, "target_size": target, "extra": extra,
                "glues": glues, "fixed": fixed, "seed": seed, "name": stem,
            }


def write_set(name: str, out_dir: str | Path, per_cell: int = 5, to: str = "reference") -> int:
    """Write an instance set of the paper into ``out_dir``; return how many files were written.

    Files already there are kept (so an interrupted run resumes); each file
    is written under a temporary name and renamed, so none is left half done.
    """
    if to not in ("reference", "native"):
        raise ParameterError("to", f"expected reference or native, got {to!r}")
    members = list(set_members(name, per_cell))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = 0
    for filename, params in members:
        path = out / filename
        if path.exists():
            continue
        inst = generate(**params)
        inst = replace(inst, meta={**inst.meta, "set": name})
        tmp = path.with_name(f".{filename}.tmp")
        formats.save(inst, tmp, to=to)
        os.replace(tmp, path)
        written += 1
    return written
