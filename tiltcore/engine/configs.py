"""The CONFIG and EXACT goals: towards, or exactly onto, a configuration R (RRT, plan shortening).

Both are guided by the Hausdorff cost-to-go (paper, Sec. III-C) between a
state's tiles and R's, over the distance maps of R's cells.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .distances import fill_within
from .goal import EXACT, INF, Goal
from .heuristics import PRUNED, group_cells
from .kernels import bond_labels, canonicalize, clear_occupancy, fill_occupancy
from .steps import kind_at

def load_config(goal: Goal, state: np.ndarray, a, scratch, queue: np.ndarray, reach: int = 0) -> None:
    """Make ``state`` (canonical) the configuration of ``goal``: fills its tables in place.

    ``a`` is the instance's Arrays, ``scratch`` its Scratch buffers; with a
    ``reach``, distances of ``reach`` or more are all ``reach``
    (:func:`fill_within`), which is cheaper and all a search capped at
    ``reach`` steps can tell apart.
    """
    goal.cfg_state[:] = state
    config_tables(
        goal.cfg_state, a.kind, a.group_start, len(a.kind_glues), a.blocked, a.offs, a.fixed, a.has_seed, a.stick,
        goal.cfg_dist, goal.cfg_kmin, goal.cfg_occ, goal.cfg_label, scratch.occ, scratch.labels, scratch.stack, queue,
        reach,
    )


@njit(cache=True)
def config_tables(state, kind, group_start, nkinds, blocked, offs, fixed, has_seed, stick, cfg_dist, cfg_kmin,
                  cfg_occ, cfg_label, occ, labels, stack, queue, reach):
    """Fill the distance maps and occupancy of configuration ``state`` (canonical).

    ``cfg_dist[j]`` holds distances from tile j's cell, ``cfg_kmin[k]`` the
    smallest distance to any tile of kind k, ``cfg_occ`` kind + 1 per cell and
    ``cfg_label`` the polyomino per cell. Distances are those of
    :func:`fill_within` up to ``reach`` (0: all of them).
    """
    n = state.shape[0]
    cells = blocked.shape[0]
    far = -1 if reach <= 0 else reach
    for k in range(nkinds):
        for c in range(cells):
            cfg_kmin[k, c] = far
    for j in range(n):
        k = kind[j]
        count = fill_within(cfg_dist[j], state[j], blocked, offs, queue, reach)
        for q in range(count):
            c = queue[q]
            v = cfg_dist[j, c]
            if cfg_kmin[k, c] == far or v < cfg_kmin[k, c]:
                cfg_kmin[k, c] = v
    fill_occupancy(state, occ)
    bond_labels(state, kind, fixed, has_seed, stick, offs, occ, labels, stack)
    clear_occupancy(state, occ)
    for c in range(cells):
        cfg_occ[c] = 0
        cfg_label[c] = -1
    for j in range(n):
        cfg_occ[state[j]] = kind[j] + 1
        cfg_label[state[j]] = labels[j]


@njit(cache=True)
def hausdorff(pos, kind, group_start, cfg_kmin, cfg_dist, bound):
    """Hausdorff distance between ``pos`` and a configuration R (paper, Sec. III-C).

    Distances are shortest paths between tiles of one kind (``cfg_kmin`` and
    ``cfg_dist`` from :func:`config_tables`). Stops early once the value
    reaches ``bound`` (and returns a value >= bound then).
    """
    n = pos.shape[0]
    worst = np.int64(0)
    for i in range(n):
        v = cfg_kmin[kind[i], pos[i]]
        if v < 0:
            return INF
        if v > worst:
            worst = np.int64(v)
            if worst >= bound:
                return worst
    for g in range(group_start.shape[0] - 1):
        lo = group_start[g]
        hi = group_start[g + 1]
        for j in range(lo, hi):
            best = INF
            for i in range(lo, hi):
                v = cfg_dist[j, pos[i]]
                if v >= 0 and v < best:
                    best = np.int64(v)
                    if best <= worst:
                        break
            if best > worst:
                worst = best
                if worst >= bound:
                    return worst
    return worst


@njit(cache=True)
def polyominoes_fit(pos, kind, count, psize, pstart, pcells, cfg_state, cfg_label, cfg_occ):
    """True if every polyomino of two or more tiles sits, kinds included, inside one of R's.

    ``psize``/``pstart``/``pcells`` hold the polyominoes (heuristics.group_cells).
    """
    cells = cfg_occ.shape[0]
    for p in range(count):
        size = psize[p]
        if size < 2:
            continue
        lo = pstart[p]
        a = pcells[lo]
        ka = kind_at(pos, kind, a)
        found = False
        for j in range(cfg_state.shape[0]):
            if kind[j] != ka:
                continue
            off = np.int64(cfg_state[j]) - a
            lab = cfg_label[cfg_state[j]]
            ok = True
            for k in range(1, size):
                c = pcells[lo + k]
                y = c + off
                if y < 0 or y >= cells or cfg_label[y] != lab or cfg_occ[y] != kind_at(pos, kind, c) + 1:
                    ok = False
                    break
            if ok:
                found = True
                break
        if not found:
            return False
    return True


@njit(cache=True)
def same_state(pos, other):
    for k in range(pos.shape[0]):
        if pos[k] != other[k]:
            return False
    return True


@njit(cache=True, inline="always")
def config_value(pos, labels, count, mode, kind, group_start, psize, pstart, pcells,
                 cfg_state, cfg_dist, cfg_kmin, cfg_occ, cfg_label):
    """``(h, aux, terminal)`` towards configuration R: Hausdorff cost-to-go, or PRUNED.

    A polyomino that is not part of one of R's can never become R (bonds are
    permanent), so such configurations are pruned. In EXACT mode, reaching R
    is terminal. The arrays come as arguments (see :func:`step_value`).
    """
    if count < pos.shape[0]:
        group_cells(pos, labels, count, psize, pstart, pcells)
        if not polyominoes_fit(pos, kind, count, psize, pstart, pcells, cfg_state, cfg_label, cfg_occ):
            return PRUNED, 0, False
    h = hausdorff(pos, kind, group_start, cfg_kmin, cfg_dist, INF)
    if h >= INF:
        return PRUNED, 0, False
    if mode == EXACT and h == 0 and same_state(pos, cfg_state):
        return 0, 0, True
    return h, 0, False


@njit(cache=True)
def nearest_state(states, count, kind, fixed, has_seed, stick, offs, group_start, cfg_state, cfg_dist, cfg_kmin,
                  cfg_occ, cfg_label, occ, labels, stack, psize, pstart, pcells):
    """Index and Hausdorff distance of the stored configuration nearest to R (RRT).

    Configurations with a polyomino that does not fit one of R's are at
    infinite distance; returns (-1, INF) when all are.
    """
    best = INF
    arg = -1
    for r in range(count):
        pos = states[r]
        h = hausdorff(pos, kind, group_start, cfg_kmin, cfg_dist, best)
        if h >= best:
            continue
        fill_occupancy(pos, occ)
        c = bond_labels(pos, kind, fixed, has_seed, stick, offs, occ, labels, stack)
        clear_occupancy(pos, occ)
        if c < pos.shape[0]:
            group_cells(pos, labels, c, psize, pstart, pcells)
            if not polyominoes_fit(pos, kind, c, psize, pstart, pcells, cfg_state, cfg_label, cfg_occ):
                continue
        best = h
        arg = r
    return arg, best


@njit(cache=True)
def random_state(out, free_cells, movable, group_start, pick):
    """Put the movable tiles of ``out`` on distinct random cells and canonicalise.

    ``pick`` holds random integers; ``free_cells`` the cells tiles may take.
    """
    m = free_cells.shape[0]
    tmp = free_cells.copy()
    k = 0
    for i in range(out.shape[0]):
        if not movable[i]:
            continue
        j = k + pick[k] % (m - k)
        tmp[k], tmp[j] = tmp[j], tmp[k]
        out[i] = tmp[k]
        k += 1
    canonicalize(out, group_start)
