"""The simulator: steps, full tilts, replay of move strings, verification.

A thin layer over the compiled kernels in :mod:`tiltcore.engine.kernels` (the
one implementation of the rules), speaking in the instance's tile order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .engine import kernels as K
from .engine.arrays import Arrays, compile_instance
from .model import DIRECTIONS, Cell, Instance, InstanceError


class MoveError(ValueError):
    """A move string with a character outside N, E, S, W."""

    def __init__(self, moves: str, index: int):
        super().__init__(f"moves[{index}]: {moves[index]!r} is not one of N, E, S, W")
        self.field = "moves"
        self.index = index


def parse_moves(moves: str) -> str:
    """Check a move string (spaces and commas ignored, case folded); return it clean."""
    clean = "".join(ch for ch in moves.upper() if ch not in " ,\t\n")
    for i, ch in enumerate(clean):
        if ch not in DIRECTIONS:
            raise MoveError(clean, i)
    return clean


@dataclass(frozen=True)
class Frame:
    """A configuration: tile positions (instance order) and bonded groups."""

    xy: tuple[Cell, ...]
    polyominoes: tuple[tuple[int, ...], ...]
    moved: bool
    assembled: bool


class Simulator:
    """Steps one configuration of an instance; keeps the state as cell indices.

    The one home of the tilt rules outside the search: every step goes
    through the same compiled kernel the planners use, so what the
    simulator replays is exactly what they searched.

    Parameters
    ----------
    instance : Instance
        The board, tiles and target; the configuration starts at its tiles' positions.
    arrays : Arrays, optional
        The instance compiled to integer arrays, when the caller already has them.

    Examples
    --------
    >>> sim = Simulator(instance)
    >>> sim.step("W"), sim.tilt("S")   # did anything move?
    >>> sim.assembled                  # does a polyomino equal the target?
    """

    def __init__(self, instance: Instance, arrays: Arrays | None = None):
        self.instance = instance
        self.a = arrays or compile_instance(instance)
        self._s = self.a.scratch()
        self.pos = self.a.initial_state()
        self._next = self.pos.copy()
        self._inverse = np.argsort(self.a.order)

    # -- state -------------------------------------------------------------
    def reset(self) -> None:
        self.pos = self.a.initial_state()

    def set_xy(self, xy: list[Cell]) -> None:
        """Put the tiles (instance order) on the given cells."""
        inst = self.instance.with_positions(xy)  # validates
        self.pos = np.array([self.a.cell(*inst.tiles[i].cell) for i in self.a.order], dtype=self.a.dtype)

    def xy(self) -> tuple[Cell, ...]:
        cells = self.pos[self._inverse]
        return tuple(self.a.xy(c) for c in cells)

    def _labels(self) -> tuple[np.ndarray, int]:
        a, s = self.a, self._s
        count = K.labels_of(self.pos, a.kind, a.fixed, a.has_seed, a.stick, a.offs, s.occ, s.labels, s.stack)
        return s.labels, count

    def polyominoes(self) -> tuple[tuple[int, ...], ...]:
        """Bonded groups as sorted tuples of instance tile indices, sorted."""
        labels, count = self._labels()
        groups: list[list[int]] = [[] for _ in range(count)]
        for internal, label in enumerate(labels[: self.a.n]):
            groups[label].append(int(self.a.order[internal]))
        return tuple(sorted(tuple(sorted(g)) for g in groups if g))

    def assembled(self) -> bool:
        """True if one polyomino covers exactly the target cells."""
        a, s = self.a, self._s
        labels, count = self._labels()
        return bool(K.assembled(labels, count, self.pos, a.target_mask, len(a.target_cells), s.sizes))

    def frame(self, moved: bool = True) -> Frame:
        return Frame(self.xy(), self.polyominoes(), moved, self.assembled())

    # -- moves -------------------------------------------------------------
    def step(self, move: str) -> bool:
        """One step of every polyomino that is not blocked.

        Parameters
        ----------
        move : str
            One of ``N``, ``E``, ``S``, ``W``.

        Returns
        -------
        bool
            Whether anything moved (a step that moves nothing is no step).
        """
        a, s = self.a, self._s
        d = DIRECTIONS.index(move)
        moved = K.full_step(
            self.pos, d, a.kind, a.fixed, a.has_seed, a.stick, a.blocked, a.offs,
            s.occ, s.labels, s.blocked_poly, s.stack, s.poly_start, s.poly_tiles, self._next,
        )
        if moved:
            self.pos, self._next = self._next, self.pos
        return bool(moved)

    def tilt(self, move: str) -> bool:
        """A full tilt: steps in ``move`` until nothing moves.

        Returns
        -------
        bool
            Whether anything moved at all.
        """
        moved = False
        while self.step(move):
            moved = True
        return moved


def replay(instance: Instance, moves: str, full_tilt: bool = False) -> list[Frame]:
    """Frames after loading and after each move (``frames[k]`` after ``moves[k-1]``)."""
    moves = parse_moves(moves)
    sim = Simulator(instance)
    frames = [sim.frame(True)]
    act = sim.tilt if full_tilt else sim.step
    for m in moves:
        moved = act(m)
        frames.append(sim.frame(moved))
    return frames


def final_positions(instance: Instance, moves: str, arrays: Arrays | None = None) -> Simulator:
    """The simulator after playing ``moves`` step by step."""
    sim = Simulator(instance, arrays)
    for m in parse_moves(moves):
        sim.step(m)
    return sim


def verify(instance: Instance, moves: str, arrays: Arrays | None = None) -> bool:
    """True if stepping through ``moves`` assembles the target."""
    try:
        return final_positions(instance, moves, arrays).assembled()
    except (MoveError, InstanceError):
        return False
