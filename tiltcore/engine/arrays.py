"""An instance turned into the compact integer arrays the kernels work on."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import DIRECTIONS, Instance

#: Opposite edge of each direction index (N<->S, E<->W).
OPPOSITE = (2, 3, 0, 1)


@dataclass(eq=False)
class Arrays:
    """Board, kinds and glue table of one instance, in kernel form.

    ``order`` maps internal tile index to the instance's tile index: internally
    tiles of one kind are contiguous (``group_start`` bounds the groups) so a
    state can be put in canonical form by sorting inside groups.
    """

    instance: Instance
    pw: int
    ph: int
    blocked: np.ndarray  # uint8[cells], 1 = wall (the border included)
    offs: np.ndarray  # int64[4]
    kind: np.ndarray  # int64[n], internal order
    fixed: np.ndarray  # uint8[n], internal order
    has_seed: bool
    stick: np.ndarray  # uint8[4, K, K]
    group_start: np.ndarray  # int64[groups + 1]
    order: np.ndarray  # int64[n]: internal -> instance index
    target_mask: np.ndarray  # uint8[cells]
    target_cells: np.ndarray  # int64[|X|]
    kind_glues: list  # glues per kind
    dtype: type  # state dtype

    @property
    def n(self) -> int:
        return int(self.kind.shape[0])

    @property
    def cells(self) -> int:
        return self.pw * self.ph

    def cell(self, x: int, y: int) -> int:
        return (y + 1) * self.pw + (x + 1)

    def xy(self, cell: int) -> tuple[int, int]:
        return (int(cell) % self.pw - 1, int(cell) // self.pw - 1)

    def initial_state(self) -> np.ndarray:
        """Tile cells in internal order (not yet canonical)."""
        tiles = self.instance.tiles
        return np.array([self.cell(tiles[i].x, tiles[i].y) for i in self.order], dtype=self.dtype)

    def scratch(self) -> "Scratch":
        return Scratch(self)


class Scratch:
    """Working buffers for the kernels, allocated once per user."""

    def __init__(self, a: Arrays):
        n = max(a.n, 1)
        self.occ = np.zeros(a.cells, dtype=np.int32)
        self.labels = np.zeros(n, dtype=np.int64)
        self.blocked_poly = np.zeros(n, dtype=np.uint8)
        self.stack = np.zeros(n, dtype=np.int64)
        #: Each polyomino's tiles side by side (kernels.step_positions).
        self.poly_start = np.zeros(n + 1, dtype=np.int64)
        self.poly_tiles = np.zeros(n, dtype=np.int64)
        self.sizes = np.zeros(n, dtype=np.int64)


def compile_instance(inst: Instance) -> Arrays:
    """Build the kernel arrays of an instance."""
    b = inst.board
    pw, ph = b.width + 2, b.height + 2
    blocked = np.ones((ph, pw), dtype=np.uint8)
    blocked[1:-1, 1:-1] = b.blocked.astype(np.uint8)
    blocked = blocked.ravel()
    offs = np.array([-pw, 1, pw, -1], dtype=np.int64)

    kinds: list[tuple] = sorted({t.kind for t in inst.tiles}, key=_kind_sort_key)
    index = {k: i for i, k in enumerate(kinds)}
    order = sorted(range(len(inst.tiles)), key=lambda i: index[inst.tiles[i].kind])
    kind = np.array([index[inst.tiles[i].kind] for i in order], dtype=np.int64)
    fixed = np.array([inst.tiles[i].fixed for i in order], dtype=np.uint8)
    starts = [0] + [i for i in range(1, len(kind)) if kind[i] != kind[i - 1]] + [len(kind)]
    group_start = np.array(starts if len(kind) else [0], dtype=np.int64)

    k = max(len(kinds), 1)
    stick = np.zeros((4, k, k), dtype=np.uint8)
    rules = inst.glue_rules
    for a, (ga, _) in enumerate(kinds):
        for c, (gc, _) in enumerate(kinds):
            for d in range(4):
                stick[d, a, c] = rules.sticks(ga[d], gc[OPPOSITE[d]])

    target_mask = np.zeros(pw * ph, dtype=np.uint8)
    target_cells = np.array([(y + 1) * pw + (x + 1) for x, y in inst.target], dtype=np.int64)
    target_mask[target_cells] = 1
    dtype = np.uint16 if pw * ph < 65536 else np.int32
    return Arrays(
        instance=inst,
        pw=pw,
        ph=ph,
        blocked=blocked,
        offs=offs,
        kind=kind,
        fixed=fixed,
        has_seed=bool(fixed.any()),
        stick=stick,
        group_start=group_start,
        order=np.array(order, dtype=np.int64),
        target_mask=target_mask,
        target_cells=target_cells,
        kind_glues=[g for g, _ in kinds],
        dtype=dtype,
    )


def _kind_sort_key(kind: tuple) -> tuple:
    glues, fixed = kind
    return (not fixed, tuple("" if g is None else "~" + g for g in glues))


def direction_index(move: str) -> int:
    return DIRECTIONS.index(move)
