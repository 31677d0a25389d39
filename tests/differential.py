"""What the engine's kernels answer on one random small instance, as plain data.

:func:`observe` runs the kernels the searches are made of — a step, the
bonds, canonical form and hashing, h_GD with its pruning, the keys of
shapes and kinds, the table, the incremental step goals and whole bounded
searches — and returns their answers as JSON-ready values. The
differential test calls it compiled in its own process and, through
:func:`serve`, in a child process run with ``NUMBA_DISABLE_JIT=1``, where
the same functions run as Python: the Python is the specification, so the
two must agree exactly.
"""

from __future__ import annotations

import hashlib
import json
import random
import sys

import numpy as np
from naive import random_target

from tiltcore.building import tilings
from tiltcore.engine import keys, kernels, store
from tiltcore.engine.arrays import compile_instance
from tiltcore.engine.heuristics import PRUNED
from tiltcore.engine.search import Search, evaluate_root
from tiltcore.model import Board, GlueRules, Instance, InstanceError, Tile
from tiltcore.planners.base import Limits
from tiltcore.planners.incremental import Builder

#: Nodes each bounded search may store: enough to grow the table and the heap once.
SEARCH_NODES = 400
LABELS = ["A", "B", "C"]


def random_instance(seed: int) -> Instance:
    """A board of at most 7x6 cells with 2-6 tiles, a target of 2-4 cells, a seed in a third of them."""
    rng = random.Random(seed)
    while True:
        w, h = rng.randint(3, 7), rng.randint(3, 6)
        board = Board(w, h, np.array([[rng.random() < 0.15 for _ in range(w)] for _ in range(h)]))
        cells = board.open_cells()
        k = rng.randint(2, 4)
        n = k if rng.random() < 0.4 else rng.randint(k, min(6, len(cells) - 1)) if len(cells) > k else 0
        if n < k:
            continue
        target = random_target(rng, board, cells, k, 40)
        if target is None:
            continue
        pos = rng.sample(cells, n)
        seeded = rng.random() < 0.35
        if seeded and target[0] not in pos[1:]:
            pos[0] = target[0]
        labels = LABELS[: rng.randint(1, 3)]
        tiles = tuple(
            Tile(x, y, tuple(rng.choice(labels) if rng.random() < 0.75 else None for _ in range(4)), fixed=seeded and i == 0)
            for i, (x, y) in enumerate(pos)
        )
        pairs = [(p, q) for i, p in enumerate(labels) for q in labels[i:]]
        rules = GlueRules.of(rng.sample(pairs, rng.randint(1, len(pairs))), rng.random() < 0.3)
        try:
            return Instance(board, tiles, rules, tuple(target), name=f"diff{seed}")
        except InstanceError:
            continue


def _ints(arr) -> list[int]:
    return [int(v) for v in np.asarray(arr).ravel()]


def _digest(arr: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(arr).tobytes()).hexdigest()[:16]


def _states(a, rng: random.Random, count: int) -> list[np.ndarray]:
    """The start and ``count`` random placements of the tiles (the seed kept in its cell).

    Every other placement puts the free tiles on X moved by a random
    offset, where it fits, so that polyominoes of X's shape come up.
    """
    start = a.initial_state()
    seed = [int(i) for i in np.nonzero(a.fixed)[0]]
    taken = {int(start[i]) for i in seed}
    free = [int(c) for c in np.nonzero(a.blocked == 0)[0] if int(c) not in taken]
    out = [start]
    for k in range(count):
        cells = rng.sample(free, a.n - len(seed))
        if k % 2 == 0 and not seed:
            shift = rng.choice(free) - int(a.target_cells[0])
            shape = [int(c) + shift for c in a.target_cells]
            if all(c in free for c in shape):
                rest = [c for c in cells if c not in shape]
                cells = (shape + rest)[: len(cells)]
        it = iter(cells)
        out.append(np.array([start[i] if i in seed else next(it) for i in range(a.n)], dtype=a.dtype))
    return out


def _configurations(a, states: list[np.ndarray]) -> list:
    """Bonds, the four steps, canonical form and hash, h_GD (with and without the alternative stop)."""
    s = a.scratch()
    labels = np.zeros(a.n, np.int64)
    out = []
    gd = Search(a, "astar")
    plain = Search(a, "astar", alt_stop=False)
    z = gd.P.zobrist
    for state in states:
        kernels.fill_occupancy(state, s.occ)
        count = kernels.bond_labels(state, a.kind, a.fixed, a.has_seed, a.stick, a.offs, s.occ, labels, s.stack)
        kernels.clear_occupancy(state, s.occ)
        row = {"count": int(count), "labels": _ints(labels), "steps": []}
        for d in range(4):
            child = np.zeros(a.n, a.dtype)
            moved = kernels.full_step(
                state, d, a.kind, a.fixed, a.has_seed, a.stick, a.blocked, a.offs, s.occ, s.labels,
                s.blocked_poly, s.stack, s.poly_start, s.poly_tiles, child,
            )
            row["steps"].append([bool(moved), _ints(child)])
        canon = state.copy()
        kernels.canonicalize(canon, a.group_start)
        row["canonical"] = _ints(canon)
        row["hash"] = int(kernels.zobrist_hash(canon, a.kind, z))
        for name, search in (("gd", gd), ("gd_plain", plain)):
            search.reset(state)
            row[name] = [int(v) for v in evaluate_root(search.root, search.P, search.G, search.W, search.C)]
        out.append(row)
    return out


def _keys(rng: random.Random) -> dict:
    """Keys of random shapes and key lists, their salted forms and slots."""
    rows = []
    for _ in range(6):
        size = rng.randint(1, 8)
        rel = np.array(sorted({0} | {rng.randint(1, 200) for _ in range(size - 1)}), np.int64)
        key = keys.shape_key(rel, len(rel))
        many = np.array([rng.randint(-(2**63), 2**63 - 1) for _ in range(3)], np.int64)
        anchor = rng.randint(0, 10_000)
        rows.append([
            int(key), int(keys.keys_key(many, 3)), int(keys.salted(key, anchor)),
            int(keys.slot_of(key, (1 << 16) - 1)), int(keys.slot_of(many[0], (1 << 8) - 1)),
        ])
    return {"keys": rows}


def _table(a, states: list[np.ndarray], z: np.ndarray) -> dict:
    """Slots the transposition table gives the states, and what a lookup then finds."""
    table = np.zeros(64, np.uint32)
    bits = store.table_bits(table)
    stored = np.zeros((len(states), a.n), a.dtype)
    n = 0
    found = []
    for state in states:
        canon = state.copy()
        kernels.canonicalize(canon, a.group_start)
        h = kernels.zobrist_hash(canon, a.kind, z)
        slot, node = store.table_find(table, bits, stored[:n], canon, h)
        found.append([int(slot), int(node)])
        if node < 0:
            stored[n] = canon
            table[slot] = store.slot_value(h, n, bits)
            n += 1
    return {"table": _ints(table), "found": found}


def _searches(a) -> dict:
    """Bounded bfs, A* and greedy searches: how they end, their plans, and every stored node."""
    out = {}
    for mode in ("bfs", "astar", "greedy"):
        search = Search(a, mode, cap=16)
        o = search.run(Limits(max_nodes=SEARCH_NODES))
        n = o.nodes
        out[mode] = {
            "status": o.status, "moves": o.moves, "nodes": n, "expanded": o.expanded, "best_h": o.best_h,
            "pruned": o.pruned, "states": _digest(search.D.states[:n]), "parents": _digest(search.D.parent[:n]),
            "table": _digest(search.D.table),
        }
    return out


def _steps(inst: Instance) -> dict:
    """First steps of incremental construction: their root values and bounded searches."""
    out = {}
    fixed = {inst.seed.cell: 0} if inst.seed else None
    for heuristic in ("mmp", "mmpt", "dfp") if inst.seed else ("mmp", "mmpt"):
        builder = Builder(inst, heuristic, scale=1)
        a = builder.a
        counts = np.bincount(a.kind, minlength=len(a.kind_glues)).tolist()
        if fixed:
            fixed = {inst.seed.cell: int(a.kind[0])}
        assignment = next(tilings(inst.target, a.kind_glues, counts, inst.glue_rules, fixed), None)
        if assignment is None:
            out[heuristic] = None
            continue
        kinds = builder.kinds_of(assignment)
        first = inst.seed.cell if inst.seed else inst.target[0]
        rows = []
        for cell in inst.target:
            if cell == first or abs(cell[0] - first[0]) + abs(cell[1] - first[1]) != 1:
                continue
            state = a.initial_state()
            kernels.canonicalize(state, a.group_start)
            goal = builder.goal([a.cell(*first)], (a.cell(*cell),), kinds, state)
            search = Search(a, builder.mode, goal=goal, problem=builder.P, work=builder.W, caches=builder.C, start=state)
            o = search.run(Limits(max_nodes=SEARCH_NODES))
            rows.append([builder.root_h(state, goal), o.status, o.moves, o.nodes, _digest(search.D.states[: o.nodes])])
        out[heuristic] = rows
    return out


def observe(seed: int) -> dict:
    """Everything the kernels answer on instance ``random_instance(seed)``."""
    inst = random_instance(seed)
    a = compile_instance(inst)
    rng = random.Random(seed ^ 0x5EED)
    states = _states(a, rng, 6)
    z = Search(a, "bfs").P.zobrist
    return {
        "instance": inst.name, "configurations": _configurations(a, states), **_keys(rng),
        **_table(a, states, z), "searches": _searches(a), "steps": _steps(inst), "pruned": int(PRUNED),
    }


def serve() -> None:
    """Answer one seed a line on stdin with one JSON line of :func:`observe` on stdout."""
    np.seterr(over="ignore")  # keys wrap around on purpose
    for line in sys.stdin:
        print(json.dumps(observe(int(line))), flush=True)


if __name__ == "__main__":
    serve()
