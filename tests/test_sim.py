"""The simulator: recorded reference traces, a naive twin, and the model's invariants."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from naive import NaiveSim
from tiltcore import formats
from tiltcore.model import Board, GlueRules, Instance, Tile
from tiltcore.sim import MoveError, Simulator, final_positions, parse_moves, replay, verify

PROPERTY = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def as_lists(frame) -> tuple[list, list]:
    return [list(c) for c in frame.xy], [list(p) for p in frame.polyominoes]


# -- conformance traces --------------------------------------------------------------


def _load_trace_instance(trace: dict, via: str) -> Instance:
    inst = formats.from_data(trace["instance"])
    if via == "native":
        inst = formats.loads(formats.dumps(inst, "native"))
        assert formats.detect(formats.to_native(inst)) == "native"
    return inst


@pytest.mark.parametrize("via", ["reference", "native"])
def test_every_frame_of_every_trace_is_reproduced(trace: dict, via: str) -> None:
    inst = _load_trace_instance(trace, via)
    frames = replay(inst, trace["moves"])
    assert len(frames) == len(trace["frames"]) == len(trace["moves"]) + 1
    for k, (got, want) in enumerate(zip(frames, trace["frames"])):
        xy, polys = as_lists(got)
        assert xy == want["xy"], f"frame {k}: positions"
        assert polys == want["polyominoes"], f"frame {k}: polyominoes"
        if k > 0:
            assert got.moved == want["moved"], f"frame {k}: moved"


def test_naive_simulator_reproduces_every_trace(trace: dict) -> None:
    """The naive twin is trustworthy: it agrees with the reference recordings too."""
    sim = NaiveSim.from_instance(formats.from_data(trace["instance"]))
    frames = trace["frames"]
    assert [list(p) for p in sim.pos] == frames[0]["xy"]
    assert sim.polyominoes() == frames[0]["polyominoes"]
    for k, move in enumerate(trace["moves"], start=1):
        moved = sim.step(move)
        assert moved == frames[k]["moved"], f"frame {k}"
        assert [list(p) for p in sim.pos] == frames[k]["xy"], f"frame {k}"
        assert sim.polyominoes() == frames[k]["polyominoes"], f"frame {k}"


# -- hand-made rules -------------------------------------------------------------------

A4 = ("A", "A", "A", "A")


def make(rows: list[str], tiles: list[Tile], rules=(("A", "A"),), reflexive=False, target=None) -> Instance:
    """An instance from a picture: ``#`` blocked, ``.`` open."""
    blocked = [[c == "#" for c in row] for row in rows]
    board = Board(len(rows[0]), len(rows), blocked)
    target = target or [tiles[0].cell]
    return Instance(board, tuple(tiles), GlueRules.of(rules, reflexive), tuple(target))


def test_blocked_chain_stops_polyomino_behind() -> None:
    inst = make(["....#"], [Tile(1, 0), Tile(2, 0), Tile(3, 0)], rules=())
    sim = Simulator(inst)
    assert not sim.step("E")
    assert sim.xy() == ((1, 0), (2, 0), (3, 0))
    assert sim.step("W")
    assert sim.xy() == ((0, 0), (1, 0), (2, 0))


def test_gap_lets_front_tile_move_and_rear_follow() -> None:
    inst = make(["......"], [Tile(0, 0), Tile(2, 0)], rules=())
    sim = Simulator(inst)
    assert sim.step("E")
    assert sim.xy() == ((1, 0), (3, 0))


def test_facing_glues_bond_after_a_step_and_move_together() -> None:
    inst = make(["....", "...."], [Tile(0, 0, (None, "A", None, None)), Tile(2, 0, (None, None, None, "B"))],
                rules=(("A", "B"),))
    sim = Simulator(inst)
    sim.step("W")  # the second tile slides next to the first and bonds
    assert sim.polyominoes() == ((0, 1),)
    sim.step("S")
    assert sim.xy() == ((0, 1), (1, 1))


def test_null_glue_never_sticks_even_with_reflexive_rules() -> None:
    inst = make(["..."], [Tile(0, 0, (None, None, None, None)), Tile(1, 0, (None, None, None, None))],
                rules=(), reflexive=True)
    assert Simulator(inst).polyominoes() == ((0,), (1,))


def test_reflexive_rules_bond_equal_glues_without_a_pair() -> None:
    tiles = [Tile(0, 0, ("B",) * 4), Tile(1, 0, ("B",) * 4)]
    assert Simulator(make(["..."], tiles, rules=(), reflexive=True)).polyominoes() == ((0, 1),)
    assert Simulator(make(["..."], tiles, rules=(), reflexive=False)).polyominoes() == ((0,), (1,))


def test_seed_blocks_like_a_wall_and_tiles_bond_only_through_it() -> None:
    seed = Tile(0, 0, A4, fixed=True)
    inst = make(["....", "...."], [seed, Tile(2, 1, A4), Tile(3, 1, A4)], target=[(0, 0), (1, 0), (2, 0)])
    sim = Simulator(inst)
    assert sim.polyominoes() == ((0,), (1,), (2,))  # the two free tiles touch but stay single
    assert sim.step("N")
    assert sim.polyominoes() == ((0,), (1,), (2,))
    assert sim.step("W")  # both reach the seed's row neighbour chain and join it
    assert sim.xy() == ((0, 0), (1, 0), (2, 0))
    assert sim.polyominoes() == ((0, 1, 2),)
    assert sim.assembled()
    assert not sim.step("W") and not sim.step("S")  # the seed holds its polyomino in place


def test_verify_accepts_an_assembling_plan_and_rejects_others() -> None:
    inst = make(["....", "...."], [Tile(0, 1, A4), Tile(3, 0, A4)], target=[(0, 0), (1, 0)])
    assert verify(inst, "NWW")
    assert not verify(inst, "NW")
    assert not verify(inst, "X")


def test_step_that_moves_nothing_is_reported() -> None:
    inst = make(["..", ".."], [Tile(0, 0, A4)])
    frames = replay(inst, "NWS")
    assert [f.moved for f in frames[1:]] == [False, False, True]


def test_full_tilt_replay_moves_to_the_wall() -> None:
    inst = make(["......"], [Tile(0, 0)], rules=())
    frames = replay(inst, "E", full_tilt=True)
    assert frames[-1].xy == ((5, 0),)


def test_parse_moves_folds_case_and_skips_separators() -> None:
    assert parse_moves("n, e s\tw") == "NESW"


def test_parse_moves_names_the_bad_character() -> None:
    with pytest.raises(MoveError) as e:
        parse_moves("NEX")
    assert e.value.index == 2 and "moves[2]" in str(e.value)


def test_set_xy_and_reset_restore_states() -> None:
    inst = make(["...."], [Tile(0, 0)], rules=())
    sim = final_positions(inst, "EE")
    assert sim.xy() == ((2, 0),)
    sim.set_xy([(3, 0)])
    assert sim.xy() == ((3, 0),)
    sim.reset()
    assert sim.xy() == ((0, 0),)


# -- random boards against the naive simulator -------------------------------------------

GLUES = st.sampled_from([None, "A", "B", "C"])


@st.composite
def small_instances(draw, seed: bool, reflexive: bool) -> Instance:
    """A random board up to 6x6 with up to 7 tiles, random glues and rules."""
    w = draw(st.integers(2, 6))
    h = draw(st.integers(2, 6))
    cells = [(x, y) for y in range(h) for x in range(w)]
    walls = draw(st.sets(st.sampled_from(cells), max_size=len(cells) // 3))
    free = [c for c in cells if c not in walls]
    if not free:
        walls = set()
        free = cells
    order = draw(st.permutations(free))
    n = draw(st.integers(1, min(7, len(free))))
    tiles = []
    for i, (x, y) in enumerate(order[:n]):
        glues = draw(st.tuples(GLUES, GLUES, GLUES, GLUES))
        tiles.append(Tile(x, y, glues, fixed=seed and i == 0))
    pairs = draw(st.lists(st.tuples(st.sampled_from("ABC"), st.sampled_from("ABC")), max_size=5))
    blocked = [[(x, y) in walls for x in range(w)] for y in range(h)]
    return Instance(Board(w, h, blocked), tuple(tiles), GlueRules.of(pairs, reflexive), (tiles[0].cell,))


@st.composite
def crowded_instances(draw) -> Instance:
    """A board of up to 12x12 packed with 64-110 tiles, so long chains push and block and polyominoes
    outnumber what one mask of the search holds (kernels.MASK_POLYS)."""
    w = draw(st.integers(10, 12))
    h = draw(st.integers(9, 12))
    cells = [(x, y) for y in range(h) for x in range(w)]
    walls = draw(st.sets(st.sampled_from(cells), max_size=8))
    free = [c for c in cells if c not in walls]
    order = draw(st.permutations(free))
    n = draw(st.integers(64, min(110, len(free) - 2)))
    seed = draw(st.booleans())
    tiles = []
    for i, (x, y) in enumerate(order[:n]):
        glues = tuple(draw(st.sampled_from([None, None, None, "A", "B"])) for _ in range(4))
        tiles.append(Tile(x, y, glues, fixed=seed and i == 0))
    blocked = [[(x, y) in walls for x in range(w)] for y in range(h)]
    return Instance(Board(w, h, blocked), tuple(tiles), GlueRules.of([("A", "B")], False), (tiles[0].cell,))


MOVES = st.text(alphabet="NESW", min_size=1, max_size=16)
VARIANTS = pytest.mark.parametrize(
    "seed,reflexive", [(False, False), (False, True), (True, False), (True, True)],
    ids=["plain", "reflexive", "seed", "seed-reflexive"],
)


def check_invariants(inst: Instance, xy: tuple) -> None:
    """Tile count kept, no overlaps, no tile on a blocked cell or off the board."""
    b = inst.board
    assert len(xy) == len(inst.tiles)
    assert len(set(xy)) == len(xy)
    for x, y in xy:
        assert b.is_open(x, y)
    for t, c in zip(inst.tiles, xy):
        if t.fixed:
            assert c == t.cell


@VARIANTS
@PROPERTY
@given(data=st.data())
def test_steps_match_naive_simulator_and_keep_invariants(data, seed: bool, reflexive: bool) -> None:
    inst = data.draw(small_instances(seed, reflexive))
    moves = data.draw(MOVES)
    fast = Simulator(inst)
    slow = NaiveSim.from_instance(inst)
    assert [list(p) for p in fast.polyominoes()] == slow.polyominoes()
    for move in moves:
        before_xy, before_polys = fast.xy(), fast.polyominoes()
        moved = fast.step(move)
        assert moved == slow.step(move)
        xy = fast.xy()
        assert list(xy) == slow.pos
        polys = fast.polyominoes()
        assert [list(p) for p in polys] == slow.polyominoes()
        assert fast.assembled() == slow.assembled(inst.target)
        check_invariants(inst, xy)
        # Bonds never break: every earlier polyomino lies inside a current one.
        for group in before_polys:
            assert any(set(group) <= set(p) for p in polys)
        if not moved:
            assert xy == before_xy and polys == before_polys


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=st.data())
def test_crowded_boards_step_as_the_naive_simulator_says(data) -> None:
    inst = data.draw(crowded_instances())
    fast = Simulator(inst)
    slow = NaiveSim.from_instance(inst)
    for move in data.draw(MOVES):
        assert fast.step(move) == slow.step(move)
        assert list(fast.xy()) == slow.pos
        assert [list(p) for p in fast.polyominoes()] == slow.polyominoes()
        check_invariants(inst, fast.xy())


@VARIANTS
@PROPERTY
@given(data=st.data())
def test_full_tilt_ends_at_rest_and_matches_naive(data, seed: bool, reflexive: bool) -> None:
    inst = data.draw(small_instances(seed, reflexive))
    moves = data.draw(MOVES)
    fast = Simulator(inst)
    slow = NaiveSim.from_instance(inst)
    for move in moves:
        assert fast.tilt(move) == slow.tilt(move)
        assert list(fast.xy()) == slow.pos
        rest = fast.xy()
        assert not fast.step(move)
        assert fast.xy() == rest
        check_invariants(inst, rest)


@PROPERTY
@given(data=st.data())
def test_replay_frames_agree_with_stepping(data) -> None:
    inst = data.draw(small_instances(data.draw(st.booleans()), data.draw(st.booleans())))
    moves = data.draw(MOVES)
    frames = replay(inst, moves)
    sim = Simulator(inst)
    assert frames[0].xy == sim.xy()
    for move, frame in zip(moves, frames[1:]):
        assert frame.moved == sim.step(move)
        assert frame.xy == sim.xy() and frame.polyominoes == sim.polyominoes()
    assert verify(inst, moves) == frames[-1].assembled
