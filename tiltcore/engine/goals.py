"""Goals other than "X assembled" for the compiled search, and their heuristics.

One search loop serves every planner; what a search looks for is a
:data:`Goal` (a namedtuple of arrays and integers, so numba compiles one
specialisation for all of them):

- ``GD``: the target assembled; h_GD with its pruning (heuristics.py).
- ``STEP``: one step of incremental construction (paper, Sec. III-B): the
  subassembly S gains one tile of a given kind at a given cell, h_MMP,
  h_MMPT or h_DFP guides it, and a second subassembly, a wrong bond or an S
  that can no longer slide into X is pruned. ``SLIDE`` steps move the
  finished polyomino onto X.
- ``CONFIG``: the target assembled, guided towards a given configuration R by
  the Hausdorff cost-to-go of the RRT (paper, Sec. III-C).
- ``EXACT``: exactly the configuration R (plan shortening), with the same
  consistent Hausdorff bound, so A* finds the fewest steps.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit
from numba.extending import overload

from .heuristics import PRUNED, group_cells
from .kernels import bond_labels, canonicalize, clear_occupancy, fill_occupancy

GD, STEP, CONFIG, EXACT = 0, 1, 2, 3
MMP, MMPT, DFP, SLIDE = 0, 1, 2, 3
#: Heuristic values above this are compressed so heap keys keep their order.
H_SOFT_CAP = 30000
#: Heap keys hold h in 15 bits; step values from KEY_KNEE up are squeezed
#: into [KEY_KNEE, 2 * KEY_KNEE) by :func:`key_h`.
KEY_KNEE = 16384
INF = np.int64(1 << 40)
#: A goal's fcap when no plan length caps the search.
NO_FCAP = 1 << 40

Goal = namedtuple(
    "Goal",
    "mode hmode m need_lo need_hi first_lo first_hi dest_off next_rel next_kinds sub_reach next_reach "
    "d_area thresh weight dfp pair need2_lo need2_hi dest2_off dfp2 dmaps dkeys scale "
    "cfg_state cfg_dist cfg_kmin cfg_occ cfg_label fcap "
    "n_alt alt_dest alt_rel alt_kinds alt_reach alt_need spare left sub_rel sub_kinds",
)

#: The same fields as a distinct type: searches for "X assembled" on h_GD get
#: their own compiled loop, free of the other goals' code.
GoalGD = namedtuple("GoalGD", Goal._fields)


#: The scalars of a step goal the search loop reads per node. Handing the
#: goal itself to a kernel copies its forty fields at every call (and counts
#: a reference to each of its arrays unless they are borrowed, borrow.py);
#: a tuple of plain numbers is cheap to pass.
StepParams = namedtuple(
    "StepParams",
    "m hmode pair n_alt need_lo need_hi first_lo first_hi dest_off need2_lo need2_hi scale spare thresh weight",
)


@njit(cache=True, inline="always")
def step_params(G):
    """The :data:`StepParams` of goal ``G`` (taken once per search chunk)."""
    return StepParams(
        G.m, G.hmode, G.pair, G.n_alt, G.need_lo, G.need_hi, G.first_lo, G.first_hi, G.dest_off, G.need2_lo,
        G.need2_hi, G.scale, G.spare, G.thresh, G.weight,
    )


def is_gd_goal(goal) -> bool:
    """True for a :data:`GoalGD`; a compile-time constant inside kernels."""
    return isinstance(goal, GoalGD)


@overload(is_gd_goal)
def _is_gd_goal(goal):
    answer = getattr(goal, "instance_class", None) is GoalGD

    def impl(goal):
        return answer

    return impl


def empty_goal(mode: int = GD, dtype: type = np.uint16, fcap: int = NO_FCAP) -> Goal:
    """A goal with placeholder arrays (typed like real ones) for searches that need none.

    Mode GD gives a :data:`GoalGD`; real goals replace fields (``_replace``).
    """
    i32 = np.zeros(1, np.int32)
    i64 = np.zeros(1, np.int64)
    i16 = np.zeros((1, 1), np.int16)
    return (GoalGD if mode == GD else Goal)(
        mode=mode, hmode=MMP, m=0, need_lo=0, need_hi=0, first_lo=0, first_hi=0, dest_off=0, next_rel=i64,
        next_kinds=i64, sub_reach=i32, next_reach=i32, d_area=i32, thresh=0, weight=0, dfp=i32, pair=False,
        need2_lo=0, need2_hi=0, dest2_off=0, dfp2=i32, dmaps=i16, dkeys=np.full(1, -1, np.int64), scale=1,
        cfg_state=np.zeros(1, dtype), cfg_dist=i16, cfg_kmin=i16, cfg_occ=i32, cfg_label=i32, fcap=fcap,
        n_alt=0, alt_dest=i64, alt_rel=np.zeros((1, 1), np.int64), alt_kinds=np.zeros((1, 1), np.int64),
        alt_reach=np.zeros((1, 1), np.int32), alt_need=np.zeros((1, 2), np.int64), spare=False, left=i64,
        sub_rel=i64, sub_kinds=i64,
    )


def config_goal(mode: int, n: int, cells: int, kinds: int, dtype: type) -> Goal:
    """A CONFIG or EXACT goal with room for one configuration's tables (see load_config)."""
    return empty_goal(mode, dtype)._replace(
        cfg_state=np.zeros(n, dtype), cfg_dist=np.zeros((n, cells), np.int16),
        cfg_kmin=np.zeros((max(kinds, 1), cells), np.int16), cfg_occ=np.zeros(cells, np.int32),
        cfg_label=np.zeros(cells, np.int32),
    )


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


def goal_bytes(goal: Goal) -> int:
    return sum(x.nbytes for x in goal if isinstance(x, np.ndarray))


# -- distances -----------------------------------------------------------------------


@njit(cache=True)
def fill_distances(row, start, blocked, offs, queue):
    """Shortest-path distances over open cells from ``start`` into ``row`` (-1 unreached).

    ``start`` counts as open even when it is a wall. Distances saturate at
    32767 (``row`` is int16), which keeps them lower bounds.
    """
    fill_within(row, start, blocked, offs, queue, 0)


@njit(cache=True)
def fill_within(row, start, blocked, offs, queue, reach):
    """:func:`fill_distances` up to ``reach`` (0: no limit): cells at least
    ``reach`` away, or unreached, hold ``reach``. Returns how many cells
    ``queue`` holds: those nearer than ``reach``, ``start`` first.

    A search that prunes every state of cost-to-go ``reach`` or more (an A*
    capped at a plan length) needs no more and runs the same.
    """
    n = blocked.shape[0]
    far = -1 if reach <= 0 else reach
    for c in range(row.shape[0]):
        row[c] = far
    row[start] = 0
    queue[0] = start
    head = 0
    tail = 1
    while head < tail:
        c = queue[head]
        head += 1
        dc = min(np.int64(row[c]) + 1, 32767)
        if reach > 0 and dc >= reach:
            continue
        for d in range(4):
            m = c + offs[d]
            if 0 <= m < n and row[m] == far and not blocked[m]:
                row[m] = dc
                queue[tail] = m
                tail += 1
    return tail


@njit(cache=True)
def distance_row(dmaps, dkeys, blocked, offs, x, queue):
    """Row of ``dmaps`` holding shortest-path distances from cell ``x``.

    ``x`` counts as open even when it is a wall (the paper's MMP treats the
    destination so). Rows form a direct-mapped cache keyed by ``x``: a miss
    runs one breadth-first search over the board.
    """
    slots = dkeys.shape[0]
    s = x & (slots - 1)
    if dkeys[s] != x:
        fill_distances(dmaps[s], x, blocked, offs, queue)
        dkeys[s] = x
    return s


@njit(cache=True)
def distance_with_walls(dist, blocked, offs):
    """Give each wall cell next to an open cell 1 + its nearest open neighbour's distance.

    Destinations of incremental steps may lie on walls (paper, Sec. III-B.1).
    """
    n = blocked.shape[0]
    out = dist.copy()
    for c in range(n):
        if not blocked[c]:
            continue
        best = -1
        for d in range(4):
            m = c + offs[d]
            if 0 <= m < n and not blocked[m] and dist[m] >= 0 and (best < 0 or dist[m] < best):
                best = dist[m]
        out[c] = best + 1 if best >= 0 else -1
    return out


@njit(cache=True, inline="always")
def key_h(v):
    """``v`` squeezed monotonically below 2**15, the most a heap key holds.

    Scaled step values (h_MMPT away from the target area is |A| times a
    distance) pass 2**15 easily; clamped, they would all look alike and
    the search would wander blind far from the area. Values under
    KEY_KNEE are kept; larger ones keep their order (ties aside).
    """
    if v < KEY_KNEE:
        return v
    u = np.int64(v - KEY_KNEE)
    return np.int64(KEY_KNEE + (KEY_KNEE - 1) * u // (u + KEY_KNEE))


@njit(cache=True, inline="always")
def h_mmp(d, t, x, pw):
    """h_MMP = ceil((d - d1) / 2) + d1 (paper, Sec. III-B.1)."""
    dx = abs(t % pw - x % pw)
    dy = abs(t // pw - x // pw)
    d1 = dx + dy
    return (d - d1 + 1) // 2 + d1


@njit(cache=True, inline="always")
def needs_row(hmode, d_area, thresh, x):
    """True if the step heuristic may need the distance map from destination ``x``."""
    if hmode == DFP:
        return False
    if hmode == MMPT:
        return 0 <= d_area[x] <= thresh
    return True


#: What :func:`rowless_h` answers when the value needs a distance row.
NEEDS_ROW = np.int64(-1)


@njit(cache=True, inline="always")
def rowless_h(t, x, hmode, dfp, d_area, thresh, weight):
    """The step heuristic where it needs no distance row (h_DFP, h_MMPT away from the target area), else NEEDS_ROW."""
    if hmode == DFP:
        d = dfp[t]
        if d < 0:
            return INF
        return np.int64(d)
    if hmode == MMPT:
        da_t = d_area[t]
        da_x = d_area[x]
        if da_t < 0 or da_x < 0:
            return INF
        far = max(da_t, da_x)
        if far > thresh:
            v = np.int64(weight) * far
            if v >= H_SOFT_CAP:
                v = H_SOFT_CAP + min(np.int64(far), 2000)
            return v
    return NEEDS_ROW


@njit(cache=True, inline="always")
def tile_h(t, x, row, hmode, dfp, d_area, thresh, weight, dmaps, pw):
    """The step heuristic for the tile at cell ``t`` and destination ``x`` (h_MMP, h_MMPT, h_DFP).

    ``row`` is the row of ``dmaps`` with distances from ``x`` (see needs_row).
    Plain arrays only: this runs for every candidate tile of every node.
    """
    v = rowless_h(t, x, hmode, dfp, d_area, thresh, weight)
    if v != NEEDS_ROW:
        return v
    d = dmaps[row, t]
    if d < 0:
        return INF
    return h_mmp(np.int64(d), t, x, pw)


@njit(cache=True, inline="always")
def tile_bound(t, x, hmode, dfp, d_area, thresh, weight, pw):
    """A lower bound of :func:`tile_h` that needs no distance row.

    Exact where tile_h reads no row (h_DFP, h_MMPT away from the target
    area, unreachable cells); otherwise the taxicab distance, which h_MMP
    never goes below (a shortest path is at least that long).
    """
    v = rowless_h(t, x, hmode, dfp, d_area, thresh, weight)
    if v != NEEDS_ROW:
        return v
    return np.int64(abs(t % pw - x % pw) + abs(t // pw - x // pw))


@njit(cache=True, inline="always")
def _partner_bound(pos, labels, psize, i, x, need_lo, need_hi, hmode, dfp, d_area, thresh, weight, pw):
    """The smallest :func:`tile_bound` over the single partners of first tile ``i`` (destination ``x``)."""
    lb = INF
    for j in range(need_lo, need_hi):
        if j != i and psize[labels[j]] == 1:
            v = tile_bound(pos[j], x, hmode, dfp, d_area, thresh, weight, pw)
            if v < lb:
                lb = v
    return lb


# -- incremental steps ------------------------------------------------------------------


@njit(cache=True)
def _kind_at(pos, kind, cell):
    for i in range(pos.shape[0]):
        if pos[i] == cell:
            return kind[i]
    return -1


@njit(cache=True)
def is_prefix_shape(pos, kind, pcells, lo, size, next_rel, next_kinds):
    """True if the polyomino in ``pcells[lo:lo+size]`` is the next prefix, kinds included."""
    anchor = pcells[lo]
    for k in range(size):
        c = pcells[lo + k]
        if c - anchor != next_rel[k] or _kind_at(pos, kind, c) != next_kinds[k]:
            return False
    return True


@njit(cache=True, inline="always")
def evaluate_step(pos, labels, count, P, G, W):
    """``(h, aux, terminal)`` of a configuration in an incremental step, or PRUNED.

    For callers holding the search tuples (the search root); the loop calls
    :func:`step_value` with the arrays it took out of them once per chunk.
    """
    return step_value(
        pos, labels, count, step_params(G), P.kind, P.has_seed, P.blocked, P.offs, W.psize, W.pstart, W.pcells,
        W.queue, G.next_rel, G.next_kinds, G.sub_reach, G.next_reach, G.d_area, G.dfp, G.dfp2, G.dmaps, G.dkeys,
        G.alt_dest, G.alt_rel, G.alt_kinds, G.alt_reach, G.alt_need, G.left, G.sub_rel, G.sub_kinds,
    )


@njit(cache=True)
def matching_alternative(pos, kind, pcells, lo, size, alt_rel, alt_kinds, alt_reach, n_alt, seeded):
    """Index of the alternative whose grown shape the polyomino at ``pcells[lo:lo+size]`` is, or -1.

    Without a seed the grown polyomino must also still slide into X.
    """
    anchor = pcells[lo]
    for k in range(n_alt):
        if is_prefix_shape(pos, kind, pcells, lo, size, alt_rel[k], alt_kinds[k]):
            if seeded or alt_reach[k, anchor] >= 0:
                return k
    return -1


@njit(cache=True)
def enough_singles(labels, psize, kind, left):
    """True if at least ``left[k]`` single tiles of each kind k remain.

    Tiles of one kind are contiguous (the groups of the compiled instance).
    """
    k = -1
    c = 0
    for i in range(kind.shape[0]):
        if kind[i] != k:
            if k >= 0 and c < left[k]:
                return False
            k = kind[i]
            c = 0
        if psize[labels[i]] == 1:
            c += 1
    return k < 0 or c >= left[k]


@njit(cache=True, inline="always")
def singles_h(pos, labels, psize, s, skip, x, lo, hi, hmode, blocked, offs, queue, dfp, d_area, thresh, weight,
              dmaps, dkeys, pw, best):
    """The least of ``best`` and the step values towards ``x`` of the single tiles in ``lo:hi``.

    Tile ``skip`` and the tiles of polyomino ``s`` are left out.
    """
    row = -1
    if needs_row(hmode, d_area, thresh, x):
        row = distance_row(dmaps, dkeys, blocked, offs, x, queue)
    for i in range(lo, hi):
        if i != skip and labels[i] != s and psize[labels[i]] == 1:
            v = tile_h(pos[i], x, row, hmode, dfp, d_area, thresh, weight, dmaps, pw)
            if v < best:
                best = v
    return best


@njit(cache=True, inline="always")
def alt_value(pos, labels, psize, s, anchor, sp, hmode, blocked, offs, queue, dfp, d_area, thresh, weight, dmaps,
              dkeys, pw, alt_dest, alt_need, best):
    """The smallest step heuristic over every alternative destination (see :func:`step_value`).

    ``s`` is the subassembly's label (``anchor`` its first cell), or -1 in
    the first step, where each tile of the first kind is a possible S.
    Destinations whose row-free bound cannot beat ``best`` are skipped.
    """
    for k in range(sp.n_alt):
        lo = alt_need[k, 0]
        hi = alt_need[k, 1]
        if s >= 0:
            x = anchor + alt_dest[k]
            lb = INF
            for i in range(lo, hi):
                if labels[i] != s and psize[labels[i]] == 1:
                    v = tile_bound(pos[i], x, hmode, dfp, d_area, thresh, weight, pw)
                    if v < lb:
                        lb = v
            if lb >= best:
                continue
            best = singles_h(pos, labels, psize, s, -1, x, lo, hi, hmode, blocked, offs, queue, dfp, d_area, thresh,
                             weight, dmaps, dkeys, pw, best)
        else:
            for f in range(sp.first_lo, sp.first_hi):
                x = pos[f] + alt_dest[k]
                if psize[labels[f]] != 1 or _partner_bound(pos, labels, psize, f, x, lo, hi, hmode, dfp, d_area,
                                                           thresh, weight, pw) >= best:
                    continue
                best = singles_h(pos, labels, psize, -1, f, x, lo, hi, hmode, blocked, offs, queue, dfp, d_area,
                                 thresh, weight, dmaps, dkeys, pw, best)
    return best


@njit(cache=True, inline="always")
def step_value(pos, labels, count, sp, kind, seeded, blocked, offs, psize, pstart, pcells, queue,
               next_rel, next_kinds, sub_reach, next_reach, d_area, dfp, dfp2, dmaps, dkeys,
               alt_dest, alt_rel, alt_kinds, alt_reach, alt_need, left, sub_rel, sub_kinds):
    """``(h, aux, terminal)`` of a configuration in an incremental step, or PRUNED.

    The subassembly S (``sp.m`` tiles; with a seed, the seed's polyomino) must
    stay the only polyomino of more than one tile and may grow only into the
    next prefix of the building order, which ends the step (terminal). h is
    the smallest step heuristic over the tiles of the needed kind outside S.
    Without a seed, S and the grown polyomino must still be able to slide
    into their place in X; with ``sp.spare`` other polyominoes may stand
    aside (:func:`spare_value`). ``sp`` holds the goal's scalars
    (:data:`StepParams`) and its arrays come as arguments, so no reference
    counts change per node.

    With ``sp.n_alt`` > 0 (no seed), S may grow at any of several cells
    (``alt_*``: the offset of each from S's anchor, the grown shape, its
    kinds, its reach map and the needed kind's tiles), whichever a tile
    reaches first; h is the smallest over all of them.
    """
    group_cells(pos, labels, count, psize, pstart, pcells)
    if not seeded and sp.spare:
        return spare_value(pos, labels, count, sp, kind, blocked, offs, psize, pstart, pcells, queue,
                           next_rel, next_kinds, sub_reach, next_reach, d_area, dfp, dmaps, dkeys,
                           alt_dest, alt_rel, alt_kinds, alt_reach, alt_need, left, sub_rel, sub_kinds)
    m = sp.m
    hmode = sp.hmode
    s = -1
    if seeded:
        s = labels[0]  # the seed sorts first among the tiles
        for p in range(count):
            if p != s and psize[p] > 1:
                return PRUNED, 0, False
    else:
        for p in range(count):
            if psize[p] > 1:
                if s >= 0:
                    return PRUNED, 0, False
                s = p
    pw = offs[2]
    best = INF
    if s >= 0:
        size = psize[s]
        lo = pstart[s]
        anchor = pcells[lo]
        grown = m + 2 if sp.pair else m + 1
        if size == grown and hmode != SLIDE and sp.n_alt > 0:
            if matching_alternative(pos, kind, pcells, lo, size, alt_rel, alt_kinds, alt_reach, sp.n_alt, seeded) < 0:
                return PRUNED, 0, False
            return 0, 0, True
        if size == grown and hmode != SLIDE:
            if not is_prefix_shape(pos, kind, pcells, lo, size, next_rel, next_kinds):
                return PRUNED, 0, False
            if not seeded and next_reach[anchor] < 0:
                return PRUNED, 0, False
            return 0, 0, True
        if sp.pair and size == m + 1:
            return pair_half_value(pos, labels, kind, pcells, lo, size, s, sp, dfp, dfp2)
        if size != m:
            return PRUNED, 0, False
        if sp.pair:
            # two tiles join at once (seeded DFP only): both must arrive
            for i in range(sp.need_lo, sp.need_hi):
                if labels[i] == s or dfp[pos[i]] < 0:
                    continue
                for j in range(sp.need2_lo, sp.need2_hi):
                    if j != i and labels[j] != s and dfp2[pos[j]] >= 0:
                        v = max(np.int64(dfp[pos[i]]), np.int64(dfp2[pos[j]]))
                        if v < best:
                            best = v
            if best >= INF:
                return PRUNED, 0, False
            return key_h(best * sp.scale), 0, False
        if hmode == SLIDE:
            left = next_reach[anchor]
            if left < 0:
                return PRUNED, 0, False
            return left, 0, left == 0
        if not seeded and m > 1 and sub_reach[anchor] < 0:
            return PRUNED, 0, False
        best = grow_value(pos, labels, psize, s, anchor, sp, blocked, offs, queue, d_area, dfp, dmaps, dkeys,
                          alt_dest, alt_need, pw)
    else:
        if m > 1:
            return PRUNED, 0, False
        best = first_value(pos, labels, psize, sp, blocked, offs, queue, d_area, dfp, dmaps, dkeys, alt_dest,
                           alt_need, pw)
    if best >= INF:
        return PRUNED, 0, False
    return key_h(best * sp.scale), 0, False


@njit(cache=True)
def pair_half_value(pos, labels, kind, pcells, lo, size, s, sp, dfp, dfp2):
    """``(h, aux, terminal)`` of a pair step (seed) once one of its two tiles has joined, or PRUNED.

    The other tile may come after: it can wait in a pocket of X that only
    opens to the first one's cell, and slide in once that one is built. S is
    then S and one of the pair's cells with its kind; h is the other's
    distance.
    """
    half = -1
    for k in range(size):
        c = pcells[lo + k]
        if dfp[c] == 0 and _kind_at(pos, kind, c) == kind[sp.need_lo]:
            half = 1
        elif dfp2[c] == 0 and _kind_at(pos, kind, c) == kind[sp.need2_lo]:
            half = 2
    if half < 0:
        return PRUNED, 0, False
    best = INF
    lo_j, hi_j = (sp.need2_lo, sp.need2_hi) if half == 1 else (sp.need_lo, sp.need_hi)
    dist = dfp2 if half == 1 else dfp
    for j in range(lo_j, hi_j):
        if labels[j] != s and dist[pos[j]] >= 0 and dist[pos[j]] < best:
            best = np.int64(dist[pos[j]])
    if best >= INF:
        return PRUNED, 0, False
    return key_h(best * sp.scale), 0, False


@njit(cache=True)
def spare_value(pos, labels, count, sp, kind, blocked, offs, psize, pstart, pcells, queue,
                next_rel, next_kinds, sub_reach, next_reach, d_area, dfp, dmaps, dkeys,
                alt_dest, alt_rel, alt_kinds, alt_reach, alt_need, left, sub_rel, sub_kinds):
    """:func:`step_value` without a seed where tiles X does not need may bond aside.

    Any polyomino that is the next prefix (and can still slide into X) ends
    the step. Otherwise S is any polyomino of ``sp.m`` tiles shaped like the
    current prefix (``sub_rel``, ``sub_kinds``) that can still slide into
    X, h the smallest over them; every other polyomino is spare, allowed
    while single tiles of each kind are left for the cells still to build
    (``left``). With spare tiles a second polyomino no longer dooms a
    step: it costs tiles the order can do without.
    """
    m = sp.m
    hmode = sp.hmode
    grown = m + 1
    bonded = 0
    for p in range(count):
        if psize[p] < 2:
            continue
        bonded += 1
        if hmode != SLIDE and psize[p] == grown:
            lo = pstart[p]
            anchor = pcells[lo]
            if sp.n_alt > 0:
                if matching_alternative(pos, kind, pcells, lo, grown, alt_rel, alt_kinds, alt_reach, sp.n_alt, False) >= 0:
                    return 0, 0, True
            elif next_reach[anchor] >= 0 and is_prefix_shape(pos, kind, pcells, lo, grown, next_rel, next_kinds):
                return 0, 0, True
    if bonded > (1 if m > 1 else 0) and not enough_singles(labels, psize, kind, left):
        return PRUNED, 0, False
    pw = offs[2]
    best = INF
    if m == 1:
        best = first_value(pos, labels, psize, sp, blocked, offs, queue, d_area, dfp, dmaps, dkeys, alt_dest,
                           alt_need, pw)
    else:
        for p in range(count):
            if psize[p] != m:
                continue
            lo = pstart[p]
            anchor = pcells[lo]
            if not is_prefix_shape(pos, kind, pcells, lo, m, sub_rel, sub_kinds):
                continue
            if hmode == SLIDE:
                v = np.int64(next_reach[anchor])
            elif sub_reach[anchor] < 0:
                continue
            else:
                v = grow_value(pos, labels, psize, p, anchor, sp, blocked, offs, queue, d_area, dfp, dmaps, dkeys,
                               alt_dest, alt_need, pw)
            if 0 <= v < best:
                best = v
    if best >= INF:
        return PRUNED, 0, False
    if hmode == SLIDE:
        return best, 0, best == 0
    return key_h(best * sp.scale), 0, False


@njit(cache=True, inline="always")
def grow_value(pos, labels, psize, s, anchor, sp, blocked, offs, queue, d_area, dfp, dmaps, dkeys, alt_dest,
               alt_need, pw):
    """The smallest step heuristic for growing polyomino ``s`` (first cell ``anchor``) by a single tile."""
    hmode = sp.hmode
    thresh = sp.thresh
    weight = sp.weight
    best = INF
    if sp.n_alt > 0:
        return alt_value(pos, labels, psize, s, anchor, sp, hmode, blocked, offs, queue, dfp, d_area, thresh,
                         weight, dmaps, dkeys, pw, alt_dest, alt_need, best)
    return singles_h(pos, labels, psize, s, -1, anchor + sp.dest_off, sp.need_lo, sp.need_hi, hmode, blocked, offs,
                     queue, dfp, d_area, thresh, weight, dmaps, dkeys, pw, best)


@njit(cache=True, inline="always")
def first_value(pos, labels, psize, sp, blocked, offs, queue, d_area, dfp, dmaps, dkeys, alt_dest, alt_need, pw):
    """The smallest step heuristic of the first step, where any two single tiles of the two kinds may pair up.

    A distance row per first tile is a board-wide search on a cache miss,
    so a first tile is only looked at closely when a lower bound of its
    best partner's value beats the best so far (the result is the same
    minimum), the most promising one first.
    """
    hmode = sp.hmode
    thresh = sp.thresh
    weight = sp.weight
    best = INF
    if sp.n_alt > 0:
        return alt_value(pos, labels, psize, -1, 0, sp, hmode, blocked, offs, queue, dfp, d_area, thresh,
                         weight, dmaps, dkeys, pw, alt_dest, alt_need, best)
    first_lo = sp.first_lo
    first_hi = sp.first_hi
    need_lo = sp.need_lo
    need_hi = sp.need_hi
    dest_off = sp.dest_off
    lead = -1
    lead_lb = INF
    for i in range(first_lo, first_hi):
        if psize[labels[i]] != 1:
            continue
        lb = _partner_bound(pos, labels, psize, i, pos[i] + dest_off, need_lo, need_hi, hmode, dfp, d_area, thresh,
                            weight, pw)
        if lb < lead_lb:
            lead_lb = lb
            lead = i
    if lead < 0:
        return best
    for k in range(first_lo - 1, first_hi):
        i = lead if k < first_lo else k
        if k >= first_lo and (k == lead or best <= lead_lb or psize[labels[i]] != 1):
            continue
        x = pos[i] + dest_off
        if k >= first_lo and _partner_bound(pos, labels, psize, i, x, need_lo, need_hi, hmode, dfp, d_area, thresh,
                                            weight, pw) >= best:
            continue
        best = singles_h(pos, labels, psize, -1, i, x, need_lo, need_hi, hmode, blocked, offs, queue, dfp, d_area,
                         thresh, weight, dmaps, dkeys, pw, best)
    return best


@njit(cache=True)
def catching_cells(pos, labels, s, kind, need, stick, offs, blocked, x, out):
    """Mark in ``out`` the cells where a tile of kind ``need`` would bond to polyomino ``s``.

    ``x`` (the destination) stays unmarked; the polyomino's own cells are marked
    too (DFP, paper Sec. III-B.3).
    """
    for i in range(pos.shape[0]):
        if labels[i] != s:
            continue
        out[pos[i]] = 1
        for d in range(4):
            y = pos[i] + offs[d]
            if y != x and not blocked[y] and stick[d, kind[i], need]:
                out[y] = 1


# -- configurations (RRT and shortening) ---------------------------------------------------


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
        ka = _kind_at(pos, kind, a)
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
                if y < 0 or y >= cells or cfg_label[y] != lab or cfg_occ[y] != _kind_at(pos, kind, c) + 1:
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
def evaluate_config(pos, labels, count, P, G, W):
    """``(h, aux, terminal)`` towards configuration R, for callers holding the search tuples."""
    return config_value(pos, labels, count, G.mode, P.kind, P.group_start, W.psize, W.pstart, W.pcells,
                        G.cfg_state, G.cfg_dist, G.cfg_kmin, G.cfg_occ, G.cfg_label)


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
