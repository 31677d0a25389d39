"""Board geometry: distance maps, placements, slides and the largest open region."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tiltcore import formats
from tiltcore.geometry import (
    can_move,
    can_slide_into,
    distance_map,
    largest_open_region,
    movable_placements,
    openness,
    placements,
    reachable_placements,
)
from tiltcore.model import Board, is_connected

PROPERTY = settings(max_examples=60, deadline=None)


def board(rows: list[str]) -> Board:
    return Board(len(rows[0]), len(rows), [[c == "#" for c in r] for r in rows])


@st.composite
def boards(draw, max_side: int = 7) -> Board:
    w = draw(st.integers(1, max_side))
    h = draw(st.integers(1, max_side))
    flags = draw(st.lists(st.booleans(), min_size=w * h, max_size=w * h))
    return Board(w, h, np.array(flags, dtype=bool).reshape(h, w))


SHAPES = st.sets(st.tuples(st.integers(0, 2), st.integers(0, 2)), min_size=1, max_size=4)


def brute_fits(b: Board, shape, dx: int, dy: int) -> bool:
    return all(b.is_open(x + dx, y + dy) for x, y in shape)


def brute_placements(b: Board, shape) -> set:
    return {(dx, dy) for dx in range(-3, b.width + 1) for dy in range(-3, b.height + 1) if brute_fits(b, shape, dx, dy)}


# -- distance maps ---------------------------------------------------------------------------


def test_distance_map_counts_steps_around_walls() -> None:
    b = board(["...", "##.", "..."])
    d = distance_map(b, [(0, 0)])
    assert d.dtype == np.int32 and d.shape == (3, 3)
    assert d.tolist() == [[0, 1, 2], [-1, -1, 3], [6, 5, 4]]


def test_distance_map_from_several_sources_takes_the_nearest() -> None:
    d = distance_map(board(["....."]), [(0, 0), (4, 0)])
    assert d.tolist() == [[0, 1, 2, 1, 0]]


def test_unreachable_cells_are_minus_one() -> None:
    d = distance_map(board([".#."]), [(0, 0)])
    assert d.tolist() == [[0, -1, -1]]


@pytest.mark.parametrize("cell", [(1, 0), (5, 0), (-1, 0)], ids=["blocked", "off right", "off left"])
def test_distance_map_rejects_sources_that_are_not_open(cell) -> None:
    with pytest.raises(ValueError, match="cells"):
        distance_map(board([".#."]), [cell])


@PROPERTY
@given(b=boards(), data=st.data())
def test_distance_map_is_a_shortest_path_field(b: Board, data) -> None:
    cells = b.open_cells()
    if not cells:
        assert (distance_map(b, []) == -1).all()
        return
    src = data.draw(st.sets(st.sampled_from(cells), min_size=1, max_size=3))
    d = distance_map(b, src)
    # Reference BFS, one source at a time.
    for y in range(b.height):
        for x in range(b.width):
            best = -1
            for s in src:
                one = _bfs(b, s).get((x, y), -1)
                if one >= 0 and (best < 0 or one < best):
                    best = one
            assert d[y, x] == best


def _bfs(b: Board, s) -> dict:
    dist = {s: 0}
    todo = deque([s])
    while todo:
        x, y = todo.popleft()
        for n in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
            if b.is_open(*n) and n not in dist:
                dist[n] = dist[(x, y)] + 1
                todo.append(n)
    return dist


# -- placements and slides ---------------------------------------------------------------------


def test_placements_of_a_domino_in_a_corridor() -> None:
    b = board(["....", "#..#"])
    assert placements(b, {(0, 0), (1, 0)}) == [(0, 0), (1, 0), (2, 0), (1, 1)]
    assert placements(b, {(0, 0), (0, 1)}) == [(1, 0), (2, 0)]


def test_shape_larger_than_the_board_has_no_placement() -> None:
    assert placements(board([".."]), {(0, 0), (0, 1)}) == []
    assert movable_placements(board([".."]), {(0, 0), (1, 0), (2, 0)}) == []


def test_empty_shape_is_rejected() -> None:
    with pytest.raises(ValueError, match="shape"):
        placements(board([".."]), set())


@PROPERTY
@given(b=boards(), shape=SHAPES)
def test_placements_are_exactly_the_fitting_translations(b: Board, shape) -> None:
    got = placements(b, shape)
    assert len(got) == len(set(got))
    assert set(got) == brute_placements(b, shape)


@PROPERTY
@given(b=boards(), shape=SHAPES)
def test_movable_placements_fit_and_have_a_fitting_neighbour(b: Board, shape) -> None:
    fits = brute_placements(b, shape)
    want = {(dx, dy) for dx, dy in fits if any((dx + a, dy + c) in fits for a, c in ((1, 0), (-1, 0), (0, 1), (0, -1)))}
    assert set(movable_placements(b, shape)) == want
    for dx, dy in fits:
        assert can_move(b, [(x + dx, y + dy) for x, y in shape]) == ((dx, dy) in want)


@PROPERTY
@given(b=boards(), shape=SHAPES, data=st.data())
def test_reachable_placements_are_the_component_of_the_start(b: Board, shape, data) -> None:
    fits = brute_placements(b, shape)
    if not fits:
        return
    start = data.draw(st.sampled_from(sorted(fits)))
    seen = {start}
    todo = [start]
    while todo:
        dx, dy = todo.pop()
        for a, c in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            n = (dx + a, dy + c)
            if n in fits and n not in seen:
                seen.add(n)
                todo.append(n)
    got = reachable_placements(b, shape, start)
    assert set(got) == seen and start in got and len(got) == len(seen)


def test_reachable_placements_reject_a_start_that_does_not_fit() -> None:
    with pytest.raises(ValueError, match="start_offset"):
        reachable_placements(board([".#"]), {(0, 0)}, (1, 0))


def test_can_slide_into_follows_corridors_not_walls() -> None:
    b = board(["...#...", "...#...", "......."])
    domino = [(0, 0), (1, 0)]
    assert can_slide_into(b, domino, [(5, 0), (6, 0)])  # around the wall through the bottom row
    assert can_slide_into(b, domino, domino)
    assert not can_slide_into(b, domino, [(0, 0), (0, 1)])  # not a translate
    assert not can_slide_into(b, domino, [(0, 0)])
    walled = board(["..#..", "..#.."])
    assert not can_slide_into(walled, domino, [(3, 0), (4, 0)])


# -- the largest open region -----------------------------------------------------------------


def test_largest_open_region_keeps_the_biggest_area() -> None:
    blocked = np.array([[c == "#" for c in r] for r in ["..#...", "###...", ".#...."]])
    mask = largest_open_region(blocked)
    assert mask.sum() == 10
    assert not mask[0, 0] and not mask[2, 0] and mask[0, 3]


def test_largest_open_region_of_a_full_board_is_empty() -> None:
    assert not largest_open_region(np.ones((3, 3), dtype=bool)).any()


def test_largest_open_region_breaks_ties_by_reading_order() -> None:
    mask = largest_open_region(np.array([[False, True, False]]))
    assert mask.tolist() == [[True, False, False]]


@PROPERTY
@given(b=boards(max_side=9))
def test_largest_open_region_is_an_open_connected_maximum(b: Board) -> None:
    mask = largest_open_region(b.blocked)
    cells = [(x, y) for y, x in zip(*np.nonzero(mask))]
    open_cells = b.open_cells()
    if not open_cells:
        assert not cells
        return
    assert is_connected(cells)
    assert not (mask & b.blocked).any()
    sizes = []
    left = set(open_cells)
    while left:
        comp = set(_bfs(b, next(iter(left))))
        left -= comp
        sizes.append(len(comp))
    assert len(cells) == max(sizes)


def test_openness_tells_open_rooms_from_corridors() -> None:
    room = board(["....", "....", "...."])
    corridor = board(["#.#", "#.#", "#.#"])
    assert openness(room) == pytest.approx(8 / 12)  # only its four corners have fewer than three open neighbours
    assert openness(corridor) == 0.0
    assert openness(board(["#"])) == 0.0


def test_openness_separates_the_caves_and_mazes_of_the_instance_sets(instances_dir) -> None:
    cave = formats.load(instances_dir / "p2" / "cave_13_120_5_5_notfixed_1.json")
    maze = formats.load(instances_dir / "p2" / "maze_15_120_0_3_notfixed_1.json")
    assert openness(cave.board) > 0.7 > openness(maze.board)

