"""The STEP and SLIDE goals of incremental construction (paper, Sec. III-B): h_MMP, h_MMPT, h_DFP.

A step is for the subassembly S to gain one tile of a given kind at a given
cell; the values here guide it and prune a second subassembly, a wrong bond
or an S that can no longer slide into X.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .distances import distance_row
from .goal import DFP, H_SOFT_CAP, INF, KEY_KNEE, MMPT, SLIDE
from .fits import ANY_PLACE, FIT_BONDS, fits_x, grows_into_x, ruled_out
from .heuristics import PRUNED, group_cells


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


@njit(cache=True)
def kind_at(pos, kind, cell):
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
        if c - anchor != next_rel[k] or kind_at(pos, kind, c) != next_kinds[k]:
            return False
    return True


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


@njit(cache=True)
def fit_value(pos, labels, count, sp, kind, blocked, offs, psize, pstart, pcells, queue, sub_reach, d_area, dfp,
              dmaps, dkeys, alt_dest, alt_need, sub_rel, sub_kinds, x_cells, fit_dead):
    """:func:`step_value` of a step that grows S by whatever fits (``sp.fit``, no seed).

    Any polyomino larger than S that is part of X at a place it can slide
    to ends the step. Tiles bond aside freely as long as the polyominoes
    that are still part of X somewhere (single tiles and S among them)
    hold at least |X| tiles; with ``sp.spare``, only while single tiles
    are left for every cell of X besides S; h is the smallest step heuristic from a
    single tile (with none left, a tile of such a polyomino) to a cell of
    X beside S (``alt_dest``), over every polyomino shaped like S that can
    slide into X. A grown S in ``fit_dead`` is pruned (:func:`ruled_out`).
    """
    m = sp.m
    nx = x_cells.shape[0]
    usable, singles = 0, 0
    for p in range(count):
        singles += psize[p] == 1
        if psize[p] == 1 or fits_x(pcells, pstart[p], psize[p], x_cells, blocked, offs, ANY_PLACE):
            usable += psize[p]
    if usable < nx or (sp.spare and singles < nx - (m if m > 1 else 0)):
        return PRUNED, 0, False
    for p in range(count):
        if psize[p] > m and (not sp.spare or singles >= nx - psize[p]) and \
                grows_into_x(pcells, pstart, psize, count, p, x_cells, blocked, offs, sp.fit == FIT_BONDS):
            if ruled_out(fit_dead, pcells, pstart[p], psize[p]):
                return PRUNED, 0, False  # an S the build went on from in vain
            return 0, 0, True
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
            if sub_reach[anchor] < 0 or not is_prefix_shape(pos, kind, pcells, lo, m, sub_rel, sub_kinds):
                continue
            # single tiles first; polyominoes once none is left (they join in fewer ways); cells beside S
            # that are walls where it stands open once it moves
            v = grow_value(pos, labels, psize, p, anchor, sp, blocked, offs, queue, d_area, dfp, dmaps, dkeys,
                           alt_dest, alt_need, pw)
            if v >= INF:
                v = parts_h(pos, labels, psize, pstart, pcells, count, x_cells, p, anchor, sp, blocked, offs, queue,
                            d_area, dfp, dmaps, dkeys, alt_dest, pw)
            v = min(v, H_SOFT_CAP)
            if v < best:
                best = v
    if best >= INF:
        return PRUNED, 0, False
    return key_h(best * sp.scale), 0, False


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
def sizes_and_least(pos, labels, count, psize, least):
    """Tiles per polyomino into ``psize`` and each one's least cell (its first in sorted order) into ``least``."""
    for p in range(count):
        psize[p] = 0
        least[p] = np.int64(1) << 62
    for i in range(pos.shape[0]):
        p = labels[i]
        psize[p] += 1
        if pos[i] < least[p]:
            least[p] = pos[i]


@njit(cache=True, inline="always")
def step_value(pos, labels, count, sp, kind, seeded, blocked, offs, psize, pstart, pcells, queue,
               next_rel, next_kinds, sub_reach, next_reach, d_area, dfp, dfp2, dmaps, dkeys,
               alt_dest, alt_rel, alt_kinds, alt_reach, alt_need, left, sub_rel, sub_kinds, fit_arrays):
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

    With ``sp.fit`` (no seed, one kind of free tile), S may grow by any
    tiles at once, a single tile or a whole polyomino, as long as the grown
    S is still part of X at a place it can slide to (``fit_arrays``: X's
    sorted cells and the keys of S's ruled out); ``alt_dest`` are then the
    cells of X beside S.
    """
    x_cells, fit_dead = fit_arrays
    if not seeded and sp.fit > 0 and sp.hmode != SLIDE:
        group_cells(pos, labels, count, psize, pstart, pcells)
        return fit_value(pos, labels, count, sp, kind, blocked, offs, psize, pstart, pcells, queue, sub_reach,
                         d_area, dfp, dmaps, dkeys, alt_dest, alt_need, sub_rel, sub_kinds, x_cells, fit_dead)
    if not seeded and sp.spare:
        group_cells(pos, labels, count, psize, pstart, pcells)
        return spare_value(pos, labels, count, sp, kind, blocked, offs, psize, pstart, pcells, queue,
                           next_rel, next_kinds, sub_reach, next_reach, d_area, dfp, dmaps, dkeys,
                           alt_dest, alt_rel, alt_kinds, alt_reach, alt_need, left, sub_rel, sub_kinds)
    # most children need the sizes and S's first cell alone; its sorted cells only where its shape is compared
    sizes_and_least(pos, labels, count, psize, pstart)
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
        anchor = pstart[s]
        grown = m + 2 if sp.pair else m + 1
        if (size == grown and hmode != SLIDE) or (sp.pair and size == m + 1):
            group_cells(pos, labels, count, psize, pstart, pcells)  # S's shape is compared
            lo = pstart[s]
            if size != grown:
                return pair_half_value(pos, labels, kind, pcells, lo, size, s, sp, dfp, dfp2)
            if sp.n_alt > 0:
                if matching_alternative(pos, kind, pcells, lo, size, alt_rel, alt_kinds, alt_reach, sp.n_alt,
                                        seeded) < 0:
                    return PRUNED, 0, False
                return 0, 0, True
            if not is_prefix_shape(pos, kind, pcells, lo, size, next_rel, next_kinds):
                return PRUNED, 0, False
            if not seeded and next_reach[anchor] < 0:
                return PRUNED, 0, False
            return 0, 0, True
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
def parts_h(pos, labels, psize, pstart, pcells, count, x_cells, s, anchor, sp, blocked, offs, queue, d_area, dfp,
            dmaps, dkeys, alt_dest, pw):
    """The smallest step heuristic from a tile of any polyomino part of X to a cell beside S (``s``, ``anchor``)."""
    hmode, thresh, weight = sp.hmode, sp.thresh, sp.weight
    part = np.zeros(count, np.uint8)  # 1: the polyomino is part of X somewhere
    for p in range(count):
        part[p] = psize[p] == 1 or fits_x(pcells, pstart[p], psize[p], x_cells, blocked, offs, ANY_PLACE)
    best = INF
    for k in range(sp.n_alt):
        x = anchor + alt_dest[k]
        lb = INF
        for i in range(pos.shape[0]):
            if labels[i] != s and part[labels[i]]:
                lb = min(lb, tile_bound(pos[i], x, hmode, dfp, d_area, thresh, weight, pw))
        if lb >= best:
            continue
        row = -1
        if needs_row(hmode, d_area, thresh, x):
            row = distance_row(dmaps, dkeys, blocked, offs, x, queue)
        for i in range(pos.shape[0]):
            if labels[i] != s and part[labels[i]]:
                best = min(best, tile_h(pos[i], x, row, hmode, dfp, d_area, thresh, weight, dmaps, pw))
    return best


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
        if dfp[c] == 0 and kind_at(pos, kind, c) == kind[sp.need_lo]:
            half = 1
        elif dfp2[c] == 0 and kind_at(pos, kind, c) == kind[sp.need2_lo]:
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
