"""The goals other than "X assembled" (tiltcore/engine/goals.py) against plain computations.

Step goals of incremental construction are built and evaluated through the
planner's own ``Builder`` (``goal`` and ``root_h``), with the search weight
set to 1 so values are the bare heuristics: h_MMP, h_MMPT, h_DFP, and the
rules that prune or end a step. Configuration goals (RRT, plan shortening)
are loaded with ``load_config`` and read through ``evaluate_root``; the RRT's
nearest-node query through the planner's ``RRT`` object. The right values
come from tests/naive.py (plain breadth-first distance maps, the target
area, a plain Hausdorff distance) or are worked out by hand in comments.
"""

from __future__ import annotations

import random

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from naive import VEC, distances, hausdorff, mmp_value, target_area, with_walls

from tiltcore.engine import goals as Gl
from tiltcore.engine.arrays import compile_instance
from tiltcore.engine.heuristics import PRUNED
from tiltcore.engine.kernels import canonicalize
from tiltcore.engine.search import evaluate_root, make_problem, make_work, new_caches
from tiltcore.model import Board, GlueRules, Instance, Tile
from tiltcore.planners.incremental import THRESHOLD, Builder
from tiltcore.planners.rrt import RRT

ALL_A = ("A", "A", "A", "A")
#: Kinds that bond only side by side: A's east edge to B's west edge, B's east edge to C's west edge.
KA, KB, KC = (None, "a", None, None), (None, "c", None, "b"), (None, None, None, "d")
ROW_RULES = GlueRules.of([("a", "b"), ("c", "d")])
#: A 6x4 board with a wall in the middle of row 1:
#:   ......
#:   .###..
#:   ......
#:   ......
WALLED = Board(6, 4, np.array([[0] * 6, [0, 1, 1, 1, 0, 0], [0] * 6, [0] * 6], bool))


class Steps:
    """Step goals of one instance as incremental construction builds and scores them."""

    def __init__(self, inst: Instance, heuristic: str):
        self.inst = inst
        self.builder = Builder(inst, heuristic, scale=1)
        self.a = self.builder.a

    def kind(self, glues: tuple, fixed: bool = False) -> int:
        """Internal kind index of the tiles with these glues (the seed is a kind of its own)."""
        seed_kinds = set(self.a.kind[self.a.fixed == 1].tolist())
        return next(k for k, g in enumerate(self.a.kind_glues) if g == glues and (k in seed_kinds) == fixed)

    def h(self, xy, placed, new, kinds) -> int:
        """Root value of the step adding cells ``new`` to ``placed`` with the tiles at ``xy``.

        ``kinds`` maps each cell of X to the glues of the tile it takes.
        PRUNED if the step cannot begin, 0 if the step is already done.
        """
        a = self.a
        state = np.array([a.cell(*xy[i]) for i in a.order], dtype=a.dtype)
        canonicalize(state, a.group_start)
        fixed = {self.inst.seed.cell} if self.inst.seed else set()
        kinds = {a.cell(*c): self.kind(g, c in fixed) for c, g in kinds.items()}
        goal = self.builder.goal([a.cell(*c) for c in placed], tuple(a.cell(*c) for c in new), kinds, state)
        return self.builder.root_h(state, goal)


def row_instance(tiles: list[tuple[tuple, tuple[int, int]]], target) -> Instance:
    return Instance(WALLED, tuple(Tile(x, y, g) for g, (x, y) in tiles), ROW_RULES, tuple(target))


# -- h_MMP -----------------------------------------------------------------------------------


def test_first_step_mmp_pairs_any_two_free_tiles_around_walls() -> None:
    # X = A at (0,0), B at (1,0): the first step takes any A tile and asks a B tile to reach
    # the cell east of it. A at (2,2): x = (3,2), B at (2,0) is 5 steps away round the wall
    # (Manhattan 3), h = ceil((5 - 3) / 2) + 3 = 4; A at (0,3): x = (1,3), B 6 steps away
    # (Manhattan 4), h = 5. The smallest is 4; Manhattan distances alone would give 3.
    xy = [(2, 2), (0, 3), (2, 0)]
    inst = row_instance([(KA, xy[0]), (KA, xy[1]), (KB, xy[2])], [(0, 0), (1, 0)])
    steps = Steps(inst, "mmp")
    assert steps.h(xy, [(0, 0)], [(1, 0)], {(0, 0): KA, (1, 0): KB}) == 4
    want = min(
        mmp_value(distances(inst, [x])[xy[2]], xy[2], x) for x in ((xy[0][0] + 1, xy[0][1]), (xy[1][0] + 1, xy[1][1]))
    )
    assert want == 4


def test_later_steps_measure_from_the_cell_beside_the_subassembly() -> None:
    # S = the A-B domino at (1,2)-(2,2); C must join east of B, at x = (3,2). The C tile at
    # (3,0) is 4 steps away round the wall (Manhattan 2): h = 1 + 2 = 3.
    xy = [(1, 2), (2, 2), (3, 0)]
    inst = row_instance([(KA, xy[0]), (KB, xy[1]), (KC, xy[2])], [(0, 0), (1, 0), (2, 0)])
    kinds = {(0, 0): KA, (1, 0): KB, (2, 0): KC}
    assert Steps(inst, "mmp").h(xy, [(0, 0), (1, 0)], [(2, 0)], kinds) == 3
    assert mmp_value(distances(inst, [(3, 2)])[(3, 0)], (3, 0), (3, 2)) == 3


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31))
def test_first_step_mmp_is_the_smallest_pair_value(seed: int) -> None:
    rng = random.Random(seed)
    w, h = rng.randint(3, 7), rng.randint(2, 5)
    board = Board(w, h, np.array([[rng.random() < 0.2 for _ in range(w)] for _ in range(h)]))
    cells = board.open_cells()
    pairs = [(c, (c[0] + 1, c[1])) for c in cells if board.is_open(c[0] + 1, c[1])]
    if not pairs or len(cells) < 5:
        return
    target = rng.choice(pairs)
    free = [c for c in cells if c not in target]
    xs = rng.sample(free, rng.randint(1, min(3, len(free) - 1)))
    rest = [c for c in free if c not in xs]
    ys = rng.sample(rest, rng.randint(1, min(3, len(rest))))
    inst = Instance(board, tuple([Tile(x, y, KA) for x, y in xs] + [Tile(x, y, KB) for x, y in ys]), ROW_RULES, target)
    xy = xs + ys
    steps = Steps(inst, "mmp")
    got = steps.h(xy, [target[0]], [target[1]], {target[0]: KA, target[1]: KB})
    if any((x + 1, y) in ys for x, y in xs):
        return  # an A-B pair already bonded: the step is over or pruned (tested by hand below)
    values = []
    for ax, ay in xs:
        d = distances(inst, [(ax + 1, ay)])
        values += [mmp_value(d[t], t, (ax + 1, ay)) for t in ys if t in d]
    assert got == (min(values) if values else PRUNED)


# -- h_MMPT ----------------------------------------------------------------------------------


def corridor() -> Board:
    """9x2: row 0 open, row 1 a wall except its west end, so X (a vertical domino) fits only there."""
    return Board(9, 2, np.array([[0] * 9, [0] + [1] * 8], bool))


UP, DOWN = (None, None, "s", None), ("n", None, None, None)


@pytest.mark.parametrize(
    ("a_at", "b_at", "mmpt", "mmp"),
    [
        # far: x = (8,1), a wall 9 from the area (1 + 8); B is 5 from it; 9 > 4 so h = |A| * 9 = 18.
        # h_MMP: 4 steps from x to B (x counts as open), Manhattan 4: 4.
        ((8, 0), (5, 0), 18, 4),
        # near: x = (1,1) is 1 from the area, B at (3,0) 3: both within 4, so h_MMPT = h_MMP = 3.
        ((1, 0), (3, 0), 3, 3),
    ],
)
def test_mmpt_weighs_distance_to_the_area_beyond_its_threshold(a_at, b_at, mmpt: int, mmp: int) -> None:
    inst = Instance(corridor(), (Tile(*a_at, UP), Tile(*b_at, DOWN)), GlueRules.of([("s", "n")]), ((0, 0), (0, 1)))
    kinds = {(0, 0): UP, (0, 1): DOWN}
    assert Steps(inst, "mmpt").h([a_at, b_at], [(0, 0)], [(0, 1)], kinds) == mmpt
    assert Steps(inst, "mmp").h([a_at, b_at], [(0, 0)], [(0, 1)], kinds) == mmp
    # the same from the naive area and distance maps
    area = target_area(inst)
    assert area == {(0, 0), (0, 1)}
    d_area = with_walls(inst, distances(inst, area, open_sources=False))
    x = (a_at[0], 1)
    far = max(d_area[x], d_area[b_at])
    naive_mmp = mmp_value(distances(inst, [x])[b_at], b_at, x)
    assert (len(area) * far if far > THRESHOLD else naive_mmp) == mmpt
    assert naive_mmp == mmp


# -- h_DFP -----------------------------------------------------------------------------------


def seeded_instance(free_at: tuple[int, int]) -> Instance:
    """5x4 open board, the seed at (2,1), X = seed + (3,1); every glue sticks to every glue."""
    tiles = (Tile(2, 1, ALL_A, fixed=True), Tile(*free_at, ALL_A))
    return Instance(Board.open(5, 4), tiles, GlueRules.of([("A", "A")]), ((2, 1), (3, 1)))


def test_dfp_goes_round_the_cells_where_a_tile_would_stick_too_early() -> None:
    # The tile at (0,1) would bond on reaching (1,1), (2,0) or (2,2) (next to the seed), so
    # h_DFP is its distance to x = (3,1) around those and the seed: (0,1) (0,2) (1,2) (1,3)
    # (2,3) (3,3) (3,2) (3,1), 7 steps. Plain h_MMP ignores that: 3.
    inst = seeded_instance((0, 1))
    kinds = {(2, 1): ALL_A, (3, 1): ALL_A}
    assert Steps(inst, "dfp").h([(2, 1), (0, 1)], [(2, 1)], [(3, 1)], kinds) == 7
    assert Steps(inst, "mmp").h([(2, 1), (0, 1)], [(2, 1)], [(3, 1)], kinds) == 3
    seed = (2, 1)
    catching = {seed} | {(seed[0] + dx, seed[1] + dy) for dx, dy in VEC.values()} - {(3, 1)}
    board = Board(5, 4, np.array([[(x, y) in catching for x in range(5)] for y in range(4)]))
    walled = Instance(board, (Tile(3, 1),), GlueRules(), ((3, 1),))
    assert distances(walled, [(3, 1)])[(0, 1)] == 7


def test_dfp_prunes_a_step_no_tile_can_finish() -> None:
    # the tile sits in the dead end west of the seed row: every way out passes a catching cell
    blocked = np.array([[0, 1, 0, 0, 0], [0, 0, 0, 0, 0], [0, 1, 0, 0, 0], [1, 1, 0, 0, 0]], bool)
    tiles = (Tile(2, 1, ALL_A, fixed=True), Tile(0, 0, ALL_A))
    inst = Instance(Board(5, 4, blocked), tiles, GlueRules.of([("A", "A")]), ((2, 1), (3, 1)))
    kinds = {(2, 1): ALL_A, (3, 1): ALL_A}
    assert Steps(inst, "dfp").h([(2, 1), (0, 0)], [(2, 1)], [(3, 1)], kinds) == PRUNED


# -- what prunes or ends a step ----------------------------------------------------------------


def test_a_step_ends_when_s_has_grown_into_the_next_prefix() -> None:
    # an A-B domino anywhere it can still slide to X is the first step done
    xy = [(2, 2), (3, 2), (0, 3)]
    inst = row_instance([(KA, xy[0]), (KB, xy[1]), (KA, xy[2])], [(0, 0), (1, 0)])
    for h in ("mmp", "mmpt"):
        assert Steps(inst, h).h(xy, [(0, 0)], [(1, 0)], {(0, 0): KA, (1, 0): KB}) == 0


@pytest.mark.parametrize(("spares", "want"), [(False, PRUNED), (True, 0)])
def test_a_second_polyomino_prunes_the_step_unless_spare_tiles_may_bond(spares: bool, want: int) -> None:
    # two A-B dominoes: by the paper's rule the second one prunes; with the two spare
    # tiles allowed to bond aside, either domino is the first step done
    xy = [(2, 2), (3, 2), (0, 3), (1, 3)]
    inst = row_instance([(KA, xy[0]), (KB, xy[1]), (KA, xy[2]), (KB, xy[3])], [(0, 0), (1, 0)])
    steps = Steps(inst, "mmp")
    steps.builder.spares = spares
    assert steps.h(xy, [(0, 0)], [(1, 0)], {(0, 0): KA, (1, 0): KB}) == want


@pytest.mark.parametrize(("third", "want"), [((3, 2), 0), ((1, 3), PRUNED)])
def test_s_may_grow_only_into_the_next_prefix(third, want: int) -> None:
    # S = the domino (1,2)-(2,2) of a straight X; a third tile bonding east makes the line
    # (step done), one bonding below makes an L that is no prefix of X (pruned)
    xy = [(1, 2), (2, 2), third]
    inst = Instance(Board.open(5, 4), tuple(Tile(x, y, ALL_A) for x, y in xy), GlueRules.of([("A", "A")]),
                    ((0, 0), (1, 0), (2, 0)))
    kinds = {c: ALL_A for c in inst.target}
    assert Steps(inst, "mmp").h(xy, [(0, 0), (1, 0)], [(2, 0)], kinds) == want


def spare_instance(xy: list[tuple[int, int]]) -> Instance:
    """All-A tiles at ``xy`` on an open 6x4 board, X the top row's first four cells."""
    return Instance(Board.open(6, 4), tuple(Tile(x, y, ALL_A) for x, y in xy), GlueRules.of([("A", "A")]),
                    ((0, 0), (1, 0), (2, 0), (3, 0)))


def spare_h(xy: list[tuple[int, int]], spares: bool = True) -> int:
    """Root value of the step adding X's fourth cell to the row of three at the bottom left."""
    inst = spare_instance(xy)
    steps = Steps(inst, "mmp")
    steps.builder.spares = spares
    return steps.h(xy, inst.target[:3], inst.target[3:], {c: ALL_A for c in inst.target})


S3 = [(0, 3), (1, 3), (2, 3)]


@pytest.mark.parametrize(("single", "spares", "pruned"), [(True, True, False), (False, True, True), (True, False, True)])
def test_spare_tiles_may_bond_aside_while_enough_single_tiles_are_left(single: bool, spares: bool, pruned: bool) -> None:
    # S = the row of three at the bottom left; two spare tiles bonded at (4,0)-(5,0). X
    # needs one more tile: with a single tile left at (4,2) the step goes on; without one,
    # or with the paper's rule of one polyomino only, it is pruned
    xy = S3 + [(4, 0), (5, 0)] + ([(4, 2)] if single else [])
    assert (spare_h(xy, spares) == PRUNED) == pruned


def test_either_of_two_polyominoes_shaped_like_s_may_grow() -> None:
    # a second row of three at the top: the tile at (5,0) joins it at (4,0) in one step,
    # while the row at the bottom left needs it at (3,3), five cells away
    near = spare_h(S3 + [(1, 0), (2, 0), (3, 0), (5, 0)])
    far = spare_h(S3 + [(5, 0), (5, 2)])
    assert near == 1
    assert far > near


def test_a_spare_polyomino_that_takes_a_needed_tile_prunes_the_step() -> None:
    # X needs four tiles of the one kind; S has three, the others are bonded aside
    assert spare_h(S3 + [(3, 0), (4, 0)]) == PRUNED


def test_s_that_can_no_longer_reach_its_place_prunes_the_step() -> None:
    # the domino in the west pocket is stuck, so it can never slide onto X's first two cells
    blocked = np.array([[0, 1, 0, 0, 0], [0, 1, 0, 0, 0], [1, 1, 0, 0, 0]], bool)
    tiles = (Tile(0, 0, ALL_A), Tile(0, 1, ALL_A), Tile(4, 2, ALL_A))
    inst = Instance(Board(5, 3, blocked), tiles, GlueRules.of([("A", "A")]), ((3, 0), (3, 1), (3, 2)))
    kinds = {c: ALL_A for c in inst.target}
    xy = [(0, 0), (0, 1), (4, 2)]
    assert Steps(inst, "mmp").h(xy, [(3, 0), (3, 1)], [(3, 2)], kinds) == PRUNED


def test_the_search_weight_scales_the_step_heuristic() -> None:
    xy = [(2, 2), (0, 3), (2, 0)]
    inst = row_instance([(KA, xy[0]), (KA, xy[1]), (KB, xy[2])], [(0, 0), (1, 0)])
    b = Builder(inst, "mmp", scale=3)
    a = b.a
    state = np.array([a.cell(*xy[i]) for i in a.order], dtype=a.dtype)
    canonicalize(state, a.group_start)
    kinds = {a.cell(0, 0): a.kind_glues.index(KA), a.cell(1, 0): a.kind_glues.index(KB)}
    assert b.root_h(state, b.goal([a.cell(0, 0)], (a.cell(1, 0),), kinds, state)) == 3 * 4


def test_distance_with_walls_gives_walls_one_more_than_their_nearest_open_neighbour() -> None:
    inst = Instance(WALLED, (Tile(0, 3),), GlueRules(), ((0, 0),))
    a = compile_instance(inst)
    dist = np.full(a.cells, -1, np.int64)
    for (x, y), d in distances(inst, [(0, 0)], open_sources=False).items():
        dist[a.cell(x, y)] = d
    got = Gl.distance_with_walls(dist, a.blocked, a.offs)
    want = with_walls(inst, distances(inst, [(0, 0)], open_sources=False))
    for y in range(-1, 5):
        for x in range(-1, 7):
            assert got[a.cell(x, y)] == want.get((x, y), -1), (x, y)


# -- configurations: RRT and plan shortening ------------------------------------------------------


class Towards:
    """The cost-to-go towards a configuration R, as plan shortening evaluates it (EXACT)."""

    def __init__(self, inst: Instance, r_xy, mode: int = Gl.EXACT):
        a = compile_instance(inst)
        self.a = a
        self.P, self.W, self.C = make_problem(a, alt_stop=False, prune=True), make_work(a), new_caches(a, 8)
        self.goal = Gl.config_goal(mode, a.n, a.cells, len(a.kind_glues), a.dtype)
        Gl.load_config(self.goal, self.state(r_xy), a, a.scratch(), self.W.queue)

    def state(self, xy) -> np.ndarray:
        a = self.a
        s = np.array([a.cell(*xy[i]) for i in a.order], dtype=a.dtype)
        canonicalize(s, a.group_start)
        return s

    def __call__(self, xy) -> tuple[bool, int, bool]:
        done, h, _, term = evaluate_root(self.state(xy), self.P, self.goal, self.W, self.C)
        return bool(done), int(h), bool(term)


def loose_instance(rng: random.Random) -> tuple[Instance, list, list] | None:
    """A walled board, tiles of two kinds that never bond, and two placements of them."""
    w, h = rng.randint(3, 6), rng.randint(3, 5)
    board = Board(w, h, np.array([[rng.random() < 0.3 for _ in range(w)] for _ in range(h)]))
    cells = board.open_cells()
    n = rng.randint(1, 4)
    if len(cells) < n + 1:
        return None
    one, two = rng.sample(cells, n), rng.sample(cells, n)
    tiles = tuple(Tile(x, y, ALL_A if i % 2 else (None,) * 4) for i, (x, y) in enumerate(one))
    return Instance(board, tiles, GlueRules(), (cells[0],)), one, two


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31))
def test_config_cost_to_go_is_the_hausdorff_distance(seed: int) -> None:
    made = loose_instance(random.Random(seed))
    if made is None:
        return
    inst, pos, r = made
    towards = Towards(inst, r)
    done, h, term = towards(pos)
    want = hausdorff(inst, pos, r)
    assert not done
    if want == float("inf"):
        assert h == PRUNED
    else:
        assert h == want
        kinds = [str(t.kind) for t in inst.tiles]
        same = sorted(zip(kinds, pos)) == sorted(zip(kinds, r))
        assert term == same
        if same:
            assert h == 0


def test_a_polyomino_that_is_no_part_of_r_prunes() -> None:
    # R holds a horizontal domino; a vertical one can never become it (bonds never break)
    tiles = (Tile(0, 0, ALL_A), Tile(1, 0, ALL_A), Tile(4, 3, (None,) * 4))
    inst = Instance(Board.open(5, 4), tiles, GlueRules.of([("A", "A")]), ((0, 0), (1, 0)))
    towards = Towards(inst, [(2, 1), (3, 1), (4, 3)])
    assert towards([(0, 2), (0, 3), (4, 3)])[1] == PRUNED
    # the same domino lying flat one row lower and one cell west: the tile at (1,2) is 2 from R's
    # nearest A cell, every other tile 1 or 0, so the Hausdorff distance is 2
    assert towards([(1, 2), (2, 2), (4, 3)]) == (False, 2, False)
    assert towards([(2, 1), (3, 1), (4, 3)]) == (False, 0, True)


def test_a_config_goal_is_reached_by_assembling_the_target() -> None:
    tiles = (Tile(0, 0, ALL_A), Tile(1, 0, ALL_A), Tile(4, 3, (None,) * 4))
    inst = Instance(Board.open(5, 4), tiles, GlueRules.of([("A", "A")]), ((0, 0), (1, 0)))
    towards = Towards(inst, [(2, 1), (3, 1), (4, 3)], mode=Gl.CONFIG)
    assert towards([(0, 0), (1, 0), (4, 3)])[0] is True
    assert towards([(1, 2), (2, 2), (4, 3)])[:2] == (False, 2)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31), st.integers(1, 6))
def test_rrt_nearest_node_has_the_smallest_hausdorff_distance(seed: int, count: int) -> None:
    rng = random.Random(seed)
    made = loose_instance(rng)
    if made is None:
        return
    inst, pos, r = made
    cells = inst.board.open_cells()
    rrt = RRT(inst)
    placements = [rng.sample(cells, len(pos)) for _ in range(count)]
    stored = []
    for xy in placements:
        state = np.array([rrt.a.cell(*xy[i]) for i in rrt.a.order], dtype=rrt.a.dtype)
        canonicalize(state, rrt.a.group_start)
        if rrt.tree.add(state, 0, "", 0) is not None:
            stored.append(xy)
    state = np.array([rrt.a.cell(*r[i]) for i in rrt.a.order], dtype=rrt.a.dtype)
    canonicalize(state, rrt.a.group_start)
    Gl.load_config(rrt.cfg, state, rrt.a, rrt.scratch, rrt.W.queue)
    i, d = rrt.nearest()
    want = [hausdorff(inst, xy, r) for xy in stored]
    best = min(want)
    if best == float("inf"):
        assert i == -1
    else:
        assert (i, d) == (want.index(best), best)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31))
def test_random_configurations_put_movable_tiles_on_distinct_free_cells(seed: int) -> None:
    rng = random.Random(seed)
    board = Board(6, 5, np.array([[rng.random() < 0.3 for _ in range(6)] for _ in range(5)]))
    cells = board.open_cells()
    if len(cells) < 4:
        return
    xy = rng.sample(cells, rng.randint(2, min(5, len(cells) - 1)))
    tiles = tuple(Tile(x, y, ALL_A if i % 2 else (None,) * 4, fixed=(i == 0)) for i, (x, y) in enumerate(xy))
    inst = Instance(board, tiles, GlueRules(), (xy[0],))
    a = compile_instance(inst)
    movable = (a.fixed == 0).astype(np.uint8)
    seed_cell = a.cell(*xy[0])
    free = np.array([a.cell(x, y) for x, y in cells if (x, y) != xy[0]], np.int64)
    out = a.initial_state()
    Gl.random_state(out, free, movable, a.group_start, np.array([rng.randrange(2**62) for _ in range(a.n)], np.int64))
    assert len(set(out.tolist())) == a.n
    assert out[a.fixed == 1].tolist() == [seed_cell]
    assert all(int(c) in set(free.tolist()) for c in out[a.fixed == 0])
    for g in range(len(a.group_start) - 1):
        part = out[a.group_start[g]:a.group_start[g + 1]].tolist()
        assert part == sorted(part)
