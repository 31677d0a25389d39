"""Steps that grow S by whatever fits X (option step_fit), where every two tiles that touch bond."""

from __future__ import annotations

import numpy as np
import pytest

from tiltcore import formats, planners
from tiltcore.engine import goals as Gl
from tiltcore.sim import verify

#: X: a 3x3 square on a board 10 cells wide (padded indices: row * 10 + column).
PW = 10
X = np.array(sorted(r * PW + c for r in range(3, 6) for c in range(3, 6)), np.int64)
OFFS = np.array([-PW, 1, PW, -1], np.int64)
BLOCKED = np.zeros(PW * 10, np.uint8)


def part_of_x(cells: list[tuple[int, int]], every_contact: bool) -> bool:
    """fits_x of a polyomino given as (row, column) cells of X's square, at its place in X."""
    pcells = np.array(sorted(r * PW + c for r, c in cells), np.int64)
    return bool(Gl.fits_x(pcells, 0, len(pcells), X, BLOCKED, OFFS, Gl.SLIDES_IN, every_contact))


def test_a_cell_of_x_walled_in_by_s_can_never_be_filled() -> None:
    ring = [(r, c) for r in range(3, 6) for c in range(3, 6) if (r, c) != (4, 4)]
    assert not part_of_x(ring, every_contact=False)
    assert part_of_x([cell for cell in ring if cell != (4, 5)], every_contact=False)


def test_where_every_contact_bonds_a_cell_needs_a_side_a_tile_can_step_in_from() -> None:
    # the last two cells of the middle row, open to the west only: the tile that steps into the
    # first bonds there, and the second can no longer be reached
    slot = [(r, c) for r in range(3, 6) for c in range(3, 6) if (r, c) not in ((4, 3), (4, 4))]
    assert not part_of_x(slot, every_contact=True)
    assert part_of_x(slot, every_contact=False)  # a tile that touches without bonding slides on
    notch = [(r, c) for r in range(3, 6) for c in range(3, 6) if (r, c) != (4, 3)]
    assert part_of_x(notch, every_contact=True)


def grows(pieces: list[list[tuple[int, int]]]) -> bool:
    """grows_into_x of the first piece ((row, column) cells) beside the others, all on the board."""
    cells = [sorted(r * PW + c for r, c in piece) for piece in pieces]
    pcells = np.array([c for piece in cells for c in piece], np.int64)
    psize = np.array([len(piece) for piece in cells] + [0], np.int64)
    pstart = np.concatenate([[0], np.cumsum(psize[:-1])]).astype(np.int64)
    return bool(Gl.grows_into_x(pcells, pstart, psize, len(cells), 0, X, BLOCKED, OFFS, True))


def test_s_grows_only_where_the_pieces_left_can_fill_what_x_then_misses() -> None:
    s = [(r, c) for r in range(3, 6) for c in range(3, 6) if r != 3 or c == 3]  # X but two cells of a row
    assert grows([s, [(7, 1), (7, 2)]])  # a domino lying as the gap does
    assert not grows([s, [(1, 7), (2, 7)]])  # one standing: it fits X, but not there
    assert grows([s, [(1, 7), (2, 7)], [(8, 8)], [(1, 1)]])  # two single tiles are enough


@pytest.mark.parametrize("file", ["p1/cave_3_30_3_1_notfixed_1", "p1/cave_6_30_3_1_notfixed_1",
                                  "p1/cave_6_20_0_1_notfixed_1",
                                  "p1/maze_5_20_1_1_notfixed_1", "p2/cave_13_40_3_1_notfixed_1"])
def test_steps_that_grow_s_by_whatever_fits_build_targets_that_stick_everywhere(instances_dir, file: str) -> None:
    inst = formats.load(instances_dir / f"{file}.json")
    again = None
    for _ in range(2):
        r = planners.solve(inst, "mmpt", timeout=None, max_nodes=1_000_000, options={"step_fit": True})
        assert r.status == "solved" and r.verified and verify(inst, r.moves), r
        assert again is None or (r.moves, r.nodes) == again
        again = (r.moves, r.nodes)


def test_step_fit_leaves_instances_with_several_kinds_to_the_building_orders(instances_dir) -> None:
    inst = formats.load(instances_dir / "p1" / "cave_4_40_0_3_notfixed_1.json")
    plain = planners.solve(inst, "mmpt", timeout=None, max_nodes=2_000_000)
    fit = planners.solve(inst, "mmpt", timeout=None, max_nodes=2_000_000, options={"step_fit": True})
    assert (fit.status, fit.moves, fit.nodes) == (plain.status, plain.moves, plain.nodes)
