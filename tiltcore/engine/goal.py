"""The goal record every compiled search reads, its modes and constants (goals.py lists the goals)."""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit
from numba.extending import overload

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
    "n_alt alt_dest alt_rel alt_kinds alt_reach alt_need spare left sub_rel sub_kinds fit x_cells fit_dead",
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
    "m hmode pair n_alt need_lo need_hi first_lo first_hi dest_off need2_lo need2_hi scale spare thresh weight fit",
)


@njit(cache=True, inline="always")
def step_params(G):
    """The :data:`StepParams` of goal ``G`` (taken once per search chunk)."""
    return StepParams(
        G.m, G.hmode, G.pair, G.n_alt, G.need_lo, G.need_hi, G.first_lo, G.first_hi, G.dest_off, G.need2_lo,
        G.need2_hi, G.scale, G.spare, G.thresh, G.weight, G.fit,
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
        sub_rel=i64, sub_kinds=i64, fit=0, x_cells=i64, fit_dead=np.zeros(0, np.int64),
    )


def config_goal(mode: int, n: int, cells: int, kinds: int, dtype: type) -> Goal:
    """A CONFIG or EXACT goal with room for one configuration's tables (see load_config)."""
    return empty_goal(mode, dtype)._replace(
        cfg_state=np.zeros(n, dtype), cfg_dist=np.zeros((n, cells), np.int16),
        cfg_kmin=np.zeros((max(kinds, 1), cells), np.int16), cfg_occ=np.zeros(cells, np.int32),
        cfg_label=np.zeros(cells, np.int32),
    )


def goal_bytes(goal: Goal) -> int:
    return sum(x.nbytes for x in goal if isinstance(x, np.ndarray))
