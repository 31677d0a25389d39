"""Move scripts: repeats, groups, full tilts, and errors that say where and what."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tiltcore.model import Board, GlueRules, Instance, Tile
from tiltcore.moves import MoveScriptError, TooLong, TooManySteps, expand, plain, play_plan, replay, to_string
from tiltcore.sim import MoveError, Simulator
from tiltcore.sim import replay as sim_replay


def line_instance() -> Instance:
    """A 5x3 open board with one tile at (2, 1)."""
    return Instance(Board.open(5, 3), (Tile(2, 1),), GlueRules(), ((2, 1),))


@given(st.text(alphabet="NESWnesw ,", max_size=60))
def test_a_plain_string_expands_to_itself(s: str) -> None:
    clean = "".join(ch for ch in s.upper() if ch in "NESW")
    moves = expand(s)
    assert plain(moves) == clean
    assert to_string(moves) == clean


@given(st.lists(st.tuples(st.sampled_from("NESW"), st.booleans()), max_size=30))
def test_written_out_moves_read_back(moves: list[tuple[str, bool]]) -> None:
    assert expand(to_string(moves)) == moves


@settings(max_examples=50)
@given(st.text(alphabet="NESW*", min_size=1, max_size=8).filter(lambda s: s[0] != "*" and "**" not in s),
       st.integers(1, 6))
def test_a_group_repeats_its_expansion(body: str, n: int) -> None:
    assert expand(f"({body})x{n}") == expand(body) * n


def test_repeats_groups_and_tilts() -> None:
    assert to_string(expand("Nx3")) == "NNN"
    assert to_string(expand("(NE)x2 S*")) == "NENES*"
    assert to_string(expand("(N(ES)x2)x2")) == "NESESNESES"
    assert expand("w*x2") == [("W", True), ("W", True)]
    assert expand("") == []
    assert plain(expand("NS*")) is None


@pytest.mark.parametrize("script, index, words", [
    ("NE(", 2, "never closed"),
    ("N)", 1, "closes no group"),
    ("N3", 1, "x before it"),
    ("Nx", 1, "x<count>"),
    ("NXS", 1, "'X' is not one of N, E, S, W"),
    ("Nx0", 2, "at least 1"),
    ("*N", 0, "follows a direction"),
    ("(N)*", 3, "not a group"),
    ("NEQ", 2, "'Q'"),
    ("x2", 0, "repeats it"),
])
def test_errors_name_the_position_and_the_problem(script: str, index: int, words: str) -> None:
    with pytest.raises(MoveScriptError) as e:
        expand(script)
    assert e.value.index == index
    assert words in e.value.problem
    assert str(e.value).startswith(f"moves[{index}]: ")
    assert isinstance(e.value, MoveError)  # callers that catch move errors catch these too


def test_a_huge_expansion_is_refused_before_it_is_built() -> None:
    with pytest.raises(TooLong, match="more than 1000 moves") as e:
        expand("((NESW)x1000)x1000000000", limit=1000)
    assert e.value.limit == 1000
    assert len(expand("(NESW)x250", limit=1000)) == 1000


def test_deep_nesting_is_refused() -> None:
    with pytest.raises(MoveScriptError, match="nest"):
        expand("(" * 500 + "N" + ")" * 500)


def test_a_full_tilt_runs_until_nothing_moves() -> None:
    inst = line_instance()
    frames = replay(inst, expand("E*W"))
    assert [f.xy for f in frames] == [((2, 1),), ((4, 1),), ((3, 1),)]
    assert [f.moved for f in frames[1:]] == [True, True]
    frames = replay(inst, expand("E*E*"))
    assert [f.moved for f in frames[1:]] == [True, False]


def test_plain_strings_replay_as_the_simulator_does() -> None:
    inst = line_instance()
    for moves in ("NNEESW", "WWWW"):
        for tilt in (False, True):
            ours = replay(inst, expand(moves), tilt)
            assert ours == sim_replay(inst, moves, tilt)


@settings(max_examples=40)
@given(st.lists(st.tuples(st.sampled_from("NESW"), st.booleans()), max_size=25), st.integers(0, 30))
def test_frames_from_a_later_one_on_are_the_tail_of_all_frames(moves: list[tuple[str, bool]], first: int) -> None:
    whole = replay(line_instance(), moves)
    tail = replay(line_instance(), moves, first=min(first, len(moves)))
    assert [(f.xy, f.moved, f.polyominoes) for f in tail] == [(f.xy, f.moved, f.polyominoes) for f in whole[min(first, len(moves)):]]


def test_tilt_mode_turns_every_move_into_a_tilt() -> None:
    inst = line_instance()
    sim = Simulator(inst)
    sim.tilt("W")
    assert replay(inst, expand("Wx1"), full_tilt=True)[-1].xy == sim.xy()
    assert np.array_equal(np.array(replay(inst, expand("W"), True)[-1].xy), [[0, 1]])


def test_tilt_replay_takes_scripts(tmp_path, capsys) -> None:
    import json

    from tiltcore import formats
    from tiltcore.cli import main

    path = tmp_path / "line.json"
    formats.save(line_instance(), path, to="native")
    assert main(["replay", str(path), "--moves", "E* Wx2 (N)x1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["moved"] == [True, True, True, True]
    assert (out["tiles"][0]["x"], out["tiles"][0]["y"]) == (2, 0)
    # a plain string answers exactly as the simulator's own replay
    assert main(["replay", str(path), "--moves", "NNEW", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    frames = sim_replay(line_instance(), "NNEW")
    assert out["moved"] == [f.moved for f in frames[1:]]
    assert [[t["x"], t["y"]] for t in out["tiles"]] == [list(c) for c in frames[-1].xy]
    assert main(["replay", str(path), "--moves", "N(E"]) == 2
    assert "moves[1]" in capsys.readouterr().err


def domino_instance() -> Instance:
    """A 6x4 board with a wall at (2, 1), tiles glued a|b and a glueless one; the target is a domino at the top left."""
    blocked = np.zeros((4, 6), dtype=bool)
    blocked[1, 2] = True
    tiles = (Tile(0, 3, (None, "a", None, None)), Tile(5, 0, (None, None, None, "b")), Tile(3, 2))
    return Instance(Board(6, 4, blocked), tiles, GlueRules.of([("a", "b")]), ((0, 0), (1, 0)))


@settings(max_examples=80, deadline=None)
@given(st.lists(st.tuples(st.sampled_from("NESW"), st.booleans()), max_size=25))
def test_a_played_plan_keeps_the_steps_that_move_and_ends_where_the_moves_end(moves: list[tuple[str, bool]]) -> None:
    inst = domino_instance()
    played = play_plan(inst, moves)
    sim = Simulator(inst)
    for d, full in moves:
        sim.tilt(d) if full else sim.step(d)
    assert played.frame.xy == sim.xy() and played.frame.assembled == sim.assembled()
    again = Simulator(inst)
    assert all(again.step(d) for d in played.steps)  # every kept step moves something
    assert play_plan(inst, expand(played.steps)).steps == played.steps
    if played.first_assembled is not None:
        assert play_plan(inst, expand(played.steps[: played.first_assembled])).frame.assembled


def test_a_plan_past_its_step_limit_says_by_which_move() -> None:
    with pytest.raises(TooManySteps) as e:
        play_plan(line_instance(), expand("E*W*E*"), limit=5)
    assert (e.value.limit, e.value.move) == (5, 1)  # E* takes 2 steps, W* 4 more
