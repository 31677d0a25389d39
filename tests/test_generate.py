"""The instance generator (paper, Sec. IV-A) and the paper's instance sets."""

from __future__ import annotations

import itertools
import json
import random
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tiltcore import formats, generate as gen
from tiltcore.generate import ParameterError, generate
from tiltcore.geometry import can_move
from tiltcore.model import VECTORS, Instance, is_connected

FACING = {(0, -1): (0, 2), (1, 0): (1, 3), (0, 1): (2, 0), (-1, 0): (3, 1)}


def check_instance(inst: Instance, board: str, size: int, target_size: int, extra: int, glues: int, fixed: bool) -> None:
    """Every promise the generator makes about one instance."""
    b = inst.board
    assert (b.width, b.height) == (size, size)
    open_cells = b.open_cells()
    assert is_connected(open_cells), "open cells form one region"
    # Target: the right size, connected, on open cells, and able to move.
    assert len(inst.target) == target_size and is_connected(inst.target)
    assert all(b.is_open(x, y) for x, y in inst.target)
    assert can_move(b, inst.target), "the target can slide at least one cell"
    # Tiles: target plus extras, none next to another, the seed in the target.
    assert len(inst.tiles) == target_size + extra
    cells = {t.cell for t in inst.tiles}
    for x, y in cells:
        assert b.is_open(x, y)
        assert not any((x + dx, y + dy) in cells for dx, dy in VECTORS.values()), "two tiles are adjacent"
    seeds = [t for t in inst.tiles if t.fixed]
    assert len(seeds) == (1 if fixed else 0)
    if fixed:
        assert seeds[0].cell in inst.target_set
        assert seeds[0].glues == {t.cell: t.glues for t in inst.target_tiles}[seeds[0].cell]
    # Glues: labels from the first k letters; the target's tiles are among the tiles.
    labels = set(gen.glue_labels(glues))
    assert all(g in labels for t in inst.tiles for g in t.glues)
    kinds = sorted(t.glues for t in inst.tiles)
    for g in {t.glues for t in inst.target_tiles}:
        assert kinds.count(g) >= [t.glues for t in inst.target_tiles].count(g)
    # Rules: the target bonds into one piece in place, and half the label pairs stick.
    rules = inst.glue_rules
    assert not rules.reflexive
    glue_at = {t.cell: t.glues for t in inst.target_tiles}
    assert set(glue_at) == inst.target_set
    bonded = _bond_components(glue_at, rules)
    assert bonded == 1, "the target's tiles bond into one polyomino"
    sticking = sum(rules.sticks(a, c) for a, c in itertools.combinations_with_replacement(sorted(labels), 2))
    total = len(labels) * (len(labels) + 1) // 2
    assert 2 * sticking >= total
    # Bookkeeping.
    assert inst.meta["board_type"] == board and inst.meta["size"] == size
    assert (inst.meta["target_size"], inst.meta["extra"], inst.meta["glues"]) == (target_size, extra, glues)
    assert inst.meta["fixed"] is fixed and inst.meta["generator_version"] == gen.GENERATOR_VERSION


def _bond_components(glue_at: dict, rules) -> int:
    left = set(glue_at)
    count = 0
    while left:
        count += 1
        todo = [left.pop()]
        while todo:
            a = todo.pop()
            for d, (ea, eb) in FACING.items():
                n = (a[0] + d[0], a[1] + d[1])
                if n in left and rules.sticks(glue_at[a][ea], glue_at[n][eb]):
                    left.discard(n)
                    todo.append(n)
    return count


def params(**over) -> dict:
    base = dict(board="cave", size=20, target_size=4, extra=1, glues=2, fixed=False, seed=3)
    base.update(over)
    return base


# -- the paper's parameters -------------------------------------------------------------------

TABLE = {
    "target_size": sorted(set(gen.INSTANCE_SETS["instanceset1"]["target"] + gen.INSTANCE_SETS["instanceset2"]["target"])),
    "size": [20, 30, 40, 80],
    "extra": sorted(set(gen.INSTANCE_SETS["instanceset1"]["extra"] + gen.INSTANCE_SETS["instanceset2"]["extra"])),
    "glues": sorted(set(gen.INSTANCE_SETS["instanceset1"]["glues"] + gen.INSTANCE_SETS["instanceset2"]["glues"])),
    "fixed": [True, False],
}
CASES = [(b, k, v) for b in gen.BOARD_TYPES for k, vs in TABLE.items() for v in vs]


@pytest.mark.parametrize("board,name,value", CASES, ids=[f"{b}-{k}={v}" for b, k, v in CASES])
def test_every_parameter_of_the_paper_table_is_accepted(board: str, name: str, value) -> None:
    p = params(board=board, **{name: value})
    if name == "target_size":
        p["size"] = 40  # the paper pairs its larger targets with boards of 40 and more
    check_instance(generate(**p), **{k: v for k, v in p.items() if k != "seed"})


@pytest.mark.parametrize("board", gen.BOARD_TYPES)
def test_largest_paper_board_generates(board: str) -> None:
    p = params(board=board, size=120, target_size=15, extra=5, glues=5, fixed=True)
    check_instance(generate(**p), **{k: v for k, v in p.items() if k != "seed"})


@settings(max_examples=30, deadline=None)
@given(
    board=st.sampled_from(gen.BOARD_TYPES),
    size=st.integers(8, 24),
    target_size=st.integers(1, 7),
    extra=st.integers(0, 4),
    glues=st.integers(1, 6),
    fixed=st.booleans(),
    seed=st.integers(0, 2**40),
)
def test_random_parameters_give_valid_instances(board, size, target_size, extra, glues, fixed, seed) -> None:
    inst = generate(board=board, size=size, target_size=target_size, extra=extra, glues=glues, fixed=fixed, seed=seed)
    check_instance(inst, board, size, target_size, extra, glues, fixed)


# -- determinism ----------------------------------------------------------------------------------


@pytest.mark.parametrize("board", gen.BOARD_TYPES)
def test_same_parameters_and_seed_give_the_same_file(board: str) -> None:
    p = params(board=board, fixed=True, seed=7)
    for to in ("reference", "native"):
        assert formats.dumps(generate(**p), to) == formats.dumps(generate(**p), to)


def test_generation_leaves_global_random_state_alone() -> None:
    random.seed(1)
    np.random.seed(1)
    a = (random.random(), np.random.random())
    random.seed(1)
    np.random.seed(1)
    generate(**params())
    assert (random.random(), np.random.random()) == a


def test_different_seeds_give_different_instances() -> None:
    seen = {formats.dumps(generate(**params(seed=s))) for s in range(5)}
    assert len(seen) == 5


def test_name_and_meta_record_the_parameters() -> None:
    inst = generate(board="cave", size=20, target_size=4, extra=1, glues=2, fixed=True, seed=7)
    assert inst.name == "cave_4_20_1_2_fixed_s7"
    assert inst.meta == {
        "generator": "tiltcore.generate", "generator_version": gen.GENERATOR_VERSION, "board_type": "cave", "size": 20,
        "target_size": 4, "extra": 1, "glues": 2, "fixed": True, "seed": 7,
    }
    back = formats.loads(formats.dumps(inst, "reference"))
    assert back.name == inst.name and back.meta == inst.meta


# -- parameter checks ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "over,field",
    [
        ({"board": "hex"}, "board"),
        ({"size": 2}, "size"),
        ({"size": "20"}, "size"),
        ({"size": 5000}, "size"),
        ({"target_size": 0}, "target_size"),
        ({"target_size": True}, "target_size"),
        ({"target_size": 500}, "target_size"),
        ({"extra": -1}, "extra"),
        ({"extra": 300}, "extra"),
        ({"glues": 0}, "glues"),
        ({"glues": 27}, "glues"),
        ({"fixed": "yes"}, "fixed"),
        ({"seed": 1.5}, "seed"),
    ],
    ids=lambda v: str(v) if not isinstance(v, str) else v,
)
def test_bad_parameters_name_the_parameter(over: dict, field: str) -> None:
    with pytest.raises(ParameterError) as e:
        generate(**params(**over))
    assert e.value.field == field
    assert str(e.value).startswith(f"{field}: ")
    assert isinstance(e.value, ValueError)


def test_target_larger_than_the_open_area_is_refused() -> None:
    with pytest.raises(ParameterError) as e:
        generate(board="cave", size=5, target_size=13, extra=0, glues=1, seed=1)
    assert e.value.field == "target_size"
    with pytest.raises(ParameterError) as e:
        generate(board="maze", size=6, target_size=30, extra=0, glues=1, seed=1)
    assert e.value.field == "target_size"


# -- the boards ---------------------------------------------------------------------------------------------


def _naive_generation(alive: np.ndarray) -> np.ndarray:
    h, w = alive.shape
    out = np.zeros_like(alive)
    for y in range(h):
        for x in range(w):
            n = sum(
                1 if not (0 <= x + dx < w and 0 <= y + dy < h) else int(alive[y + dy, x + dx])
                for dx in (-1, 0, 1) for dy in (-1, 0, 1) if dx or dy
            )
            out[y, x] = n >= 4 if alive[y, x] else n >= 5
    return out


@settings(max_examples=40, deadline=None)
@given(w=st.integers(1, 9), h=st.integers(1, 9), data=st.data())
def test_cave_automaton_applies_birth_five_survive_four_border_alive(w: int, h: int, data) -> None:
    flags = data.draw(st.lists(st.booleans(), min_size=w * h, max_size=w * h))
    alive = np.array(flags, dtype=bool).reshape(h, w)
    assert (gen._cave_generation(alive) == _naive_generation(alive)).all()


@pytest.mark.parametrize("board", gen.BOARD_TYPES)
def test_boards_are_one_open_region_of_plausible_size(board: str) -> None:
    for s in range(4):
        b = gen.random_board(board, 30, random.Random(s))
        open_cells = b.open_cells()
        assert is_connected(open_cells)
        assert 0.45 <= len(open_cells) / 900 <= 0.95


def test_maze_corridors_are_one_cell_wide_without_rooms(monkeypatch) -> None:
    monkeypatch.setattr(gen, "ROOM_SIDES", (0, 0))
    blocked = gen.maze_blocked(15, 15, random.Random(2))
    open_ = ~blocked
    for y in range(14):
        for x in range(14):
            assert open_[y : y + 2, x : x + 2].sum() < 4, "a 2x2 open square in a pure tree maze"


def test_random_polyomino_is_connected_and_normalized() -> None:
    rng = random.Random(5)
    for k in (1, 2, 7, 15):
        cells = gen.random_polyomino(k, rng)
        assert len(set(cells)) == k and is_connected(cells)
        assert min(x for x, _ in cells) == 0 and min(y for _, y in cells) == 0


def test_spanning_tree_connects_every_cell_with_n_minus_one_edges() -> None:
    cells = gen.random_polyomino(9, random.Random(1))
    edges = gen.spanning_tree(cells, random.Random(2))
    assert len(edges) == len(cells) - 1
    assert is_connected(cells) and {c for e in edges for c in e} == set(cells)
    for a, b in edges:
        assert abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1


def test_single_label_rules_always_include_the_label_with_itself() -> None:
    rules = gen.glue_rules_for([(0, 0)], [("A",) * 4], ["A"], random.Random(0))
    assert rules.sticks("A", "A")


# -- instance sets ---------------------------------------------------------------------------------------------

NAME = re.compile(r"^(cave|maze)_(\d+)_(\d+)_(\d+)_(\d+)_(fixed|notfixed)_(\d+)\.json$")


@pytest.mark.parametrize("name", list(gen.INSTANCE_SETS))
def test_instance_sets_cover_the_paper_grid(name: str) -> None:
    members = list(gen.set_members(name))
    assert len(members) == 2160
    files = [f for f, _ in members]
    assert len(set(files)) == len(files)
    grid = gen.INSTANCE_SETS[name]
    for f, p in members:
        m = NAME.match(f)
        assert m, f
        board, target, size, extra, glues, fixed, i = m.groups()
        assert p["board"] == board and p["fixed"] == (fixed == "fixed")
        assert (p["target_size"], p["size"], p["extra"], p["glues"]) == (int(target), int(size), int(extra), int(glues))
        assert int(target) in grid["target"] and int(size) in grid["size"] and 1 <= int(i) <= 5
    assert len({p["seed"] for _, p in members}) == len(members)


def test_write_set_writes_loadable_files_and_skips_existing(tmp_path: Path) -> None:
    out = tmp_path / "set1"
    assert gen.write_set("instanceset1", out, per_cell=1) == 432
    files = sorted(out.iterdir())
    assert len(files) == 432 and all(NAME.match(f.name) for f in files)
    sample = files[::97]
    for f in sample:
        doc = json.loads(f.read_text())
        assert formats.detect(doc) == "reference"
        inst = formats.from_data(doc)
        m = NAME.match(f.name).groups()
        check_instance(inst, m[0], int(m[2]), int(m[1]), int(m[3]), int(m[4]), m[5] == "fixed")
        assert inst.meta["set"] == "instanceset1" and inst.name == f.stem
    before = {f.name: f.read_bytes() for f in sample}
    sample[0].unlink()
    assert gen.write_set("instanceset1", out, per_cell=1) == 1
    assert {f.name: f.read_bytes() for f in sample} == before, "a rewritten file equals the first one"
    assert not list(out.glob(".*.tmp"))


def test_write_set_native_and_bad_arguments(tmp_path: Path) -> None:
    with pytest.raises(ParameterError) as e:
        gen.write_set("instanceset9", tmp_path)
    assert e.value.field == "set"
    with pytest.raises(ParameterError) as e:
        gen.write_set("instanceset1", tmp_path, to="xml")
    assert e.value.field == "to"
    with pytest.raises(ParameterError) as e:
        list(gen.set_members("instanceset1", per_cell=0))
    assert e.value.field == "per_cell"


def test_a_work_budget_keeps_the_instance_or_names_what_to_lower() -> None:
    p = params(board="maze", size=40, target_size=6, extra=2, seed=5)
    assert formats.dumps(generate(**p, max_cells=10**9), "native") == formats.dumps(generate(**p), "native")
    with pytest.raises(gen.ParameterError) as first:
        generate(**p, max_cells=40 * 40 - 1)  # not even one board
    assert first.value.field == "size"
    with pytest.raises(gen.ParameterError) as later:  # a target with no room: boards drawn until the budget ends
        generate(board="maze", size=40, target_size=300, seed=1, max_cells=10 * 40 * 40)
    assert later.value.field == "target_size" and "10 boards drawn" in later.value.problem
