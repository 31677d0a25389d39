"""The ``tilt`` command, called in-process and as the installed program."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tiltcore import formats
from tiltcore.cli import EXIT_BAD_INPUT, main

TILT = Path(sys.executable).parent / "tilt"

GEN = ["generate", "--board", "cave", "--size", "20", "--target-size", "4", "--extra", "1", "--glues", "2", "--seed", "7"]


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def run_program(*argv: str) -> subprocess.CompletedProcess:
    if not TILT.exists():
        pytest.skip(f"{TILT} is not installed")
    return subprocess.run([str(TILT), *map(str, argv)], capture_output=True, text=True, timeout=120)


# -- generate ---------------------------------------------------------------------------------


def test_generate_writes_the_reference_format_by_default(capsys, tmp_path: Path) -> None:
    path = tmp_path / "g.json"
    code, _, err = run(capsys, *GEN, "--fixed", "-o", path)
    assert code == 0, err
    doc = json.loads(path.read_text())
    assert formats.detect(doc) == "reference"
    assert doc["name"] == "cave_4_20_1_2_fixed_s7" and doc["meta"]["seed"] == 7
    assert doc["board"]["fixed_tiles"]
    inst = formats.from_data(doc)
    assert len(inst.tiles) == 5 and inst.has_seed


def test_generate_is_repeatable_and_native_on_request(capsys, tmp_path: Path) -> None:
    a, b, n = tmp_path / "a.json", tmp_path / "b.json", tmp_path / "n.json"
    for p in (a, b):
        assert run(capsys, *GEN, "-o", p)[0] == 0
    assert a.read_bytes() == b.read_bytes()
    assert run(capsys, *GEN, "--to", "native", "-o", n)[0] == 0
    assert formats.load(n) == formats.load(a)
    assert json.loads(n.read_text())["format"] == "tilt"


def test_generate_prints_to_stdout_without_output(capsys) -> None:
    code, out, _ = run(capsys, *GEN)
    assert code == 0
    assert formats.loads(out).name == "cave_4_20_1_2_notfixed_s7"


def test_generate_set_writes_the_grid(capsys, tmp_path: Path) -> None:
    code, _, err = run(capsys, "generate", "--set", "instanceset1", "--per-cell", "1", "-o", tmp_path / "s")
    assert code == 0
    assert "wrote 432 instances" in err
    assert len(list((tmp_path / "s").glob("*.json"))) == 432


# -- replay, show, convert ------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["seed-only", "dense11", "gen2"])
@pytest.mark.parametrize("to", ["reference", "native"])
def test_replay_json_matches_the_recorded_final_frame(capsys, tmp_path: Path, conformance_dir: Path, name: str, to: str) -> None:
    trace = json.loads((conformance_dir / f"{name}.json").read_text())
    path = tmp_path / "inst.json"
    formats.save(formats.from_data(trace["instance"]), path, to=to)
    code, out, err = run(capsys, "replay", path, "--moves", trace["moves"], "--json")
    assert code == 0, err
    got = json.loads(out)
    assert set(got) == {"tiles", "polyominoes", "assembled", "moved"}
    last = trace["frames"][-1]
    assert [[t["x"], t["y"]] for t in got["tiles"]] == last["xy"]
    assert got["polyominoes"] == last["polyominoes"]
    assert got["moved"] == [f["moved"] for f in trace["frames"][1:]]
    ref_tiles = trace["instance"]["board"]["tiles"]
    fixed = {tuple(c) for c in trace["instance"]["board"].get("fixed_tiles", [])}
    for t, r in zip(got["tiles"], ref_tiles):
        assert t["glues"] == r["glues"] and t["fixed"] == ((r["x"], r["y"]) in fixed)
    target = formats.from_data(trace["instance"]).target_set
    recorded = any(frozenset(tuple(last["xy"][i]) for i in poly) == target for poly in last["polyominoes"])
    assert got["assembled"] is recorded


def test_replay_reports_assembly(capsys, tmp_path: Path) -> None:
    inst = {"format": "tilt", "version": 1, "board": {"width": 4, "height": 2, "rows": ["....", "...."]},
            "glue_rules": {"pairs": [["A", "A"]]},
            "tiles": [{"x": 0, "y": 1, "glues": ["A"] * 4}, {"x": 3, "y": 0, "glues": ["A"] * 4}],
            "target": [[0, 0], [1, 0]]}
    path = tmp_path / "tiny.json"
    path.write_text(json.dumps(inst))
    code, out, _ = run(capsys, "replay", path, "--moves", "NWW", "--json")
    assert code == 0 and json.loads(out)["assembled"] is True
    code, out, _ = run(capsys, "replay", path, "--moves", "N W W")
    assert code == 0 and "assembled" in out and "3 moves" in out


def test_show_draws_walls_tiles_seed_and_target(capsys, tmp_path: Path) -> None:
    path = tmp_path / "g.json"
    assert run(capsys, *GEN, "--fixed", "-o", path)[0] == 0
    code, out, _ = run(capsys, "show", path)
    assert code == 0
    lines = out.splitlines()
    inst = formats.load(path)
    assert lines[0].startswith(f"{inst.name}: 20x20, 5 tiles, target 4 cells")
    grid = lines[1 : 2 * inst.board.height]
    assert len(grid) == 2 * inst.board.height - 1
    assert any("#" in row for row in grid)
    assert sum(row.count("@") for row in grid) == 1
    assert sum(row.count("+") + row.count("@") for row in grid) >= 1
    assert "@: seed" in out and "rules:" in out


def test_show_after_moves_changes_the_picture(capsys, example_path: Path) -> None:
    _, before, _ = run(capsys, "show", example_path)
    _, after, _ = run(capsys, "show", example_path, "--moves", "SSSS", "--tilt")
    assert before != after


def test_convert_both_ways_keeps_the_instance(capsys, tmp_path: Path, example_path: Path) -> None:
    native, ref = tmp_path / "n.json", tmp_path / "r.json"
    assert run(capsys, "convert", example_path, "-o", native, "--to", "native")[0] == 0
    assert run(capsys, "convert", native, "-o", ref, "--to", "reference")[0] == 0
    assert formats.detect(json.loads(native.read_text())) == "native"
    assert formats.load(ref) == formats.load(example_path) == formats.load(native)


# -- solve ------------------------------------------------------------------------------------------


def test_solve_json_has_the_lower_bound(capsys, example_path: Path) -> None:
    code, out, err = run(capsys, "solve", example_path, "--planner", "gd", "--timeout", "30", "--json")
    assert code == 0, err
    r = json.loads(out)
    assert r["status"] == "solved" and r["lower_bound"] == r["length"]


def test_solve_gives_the_incremental_planners_every_core_and_the_same_plan(capsys, instances_dir: Path) -> None:
    path = instances_dir / "p2" / "cave_13_40_0_3_fixed_1.json"
    runs = []
    for more in ([], ["--workers", "1"]):
        code, out, err = run(capsys, "solve", path, "--planner", "dfp", "--nodes", "3000000", "--json", *more)
        assert code == 0, err
        runs.append(json.loads(out))
    every, one = runs
    assert every["moves"] == one["moves"] and every["nodes"] == one["nodes"]
    assert ("steps_ahead" in every) == (len(os.sched_getaffinity(0)) > 1) and "steps_ahead" not in one


def test_solve_improve_keeps_a_verified_plan_no_longer_than_before(capsys, example_path: Path) -> None:
    code, out, err = run(capsys, "solve", example_path, "--improve", "--timeout", "5", "--json")
    assert code == 0, err
    r = json.loads(out)
    assert r["status"] == "solved" and r["verified"]
    assert r["lower_bound"] <= r["length"] == r["length_after"] <= r["length_before"]
    assert "improvements" in r


# -- the installed program ---------------------------------------------------------------------------


def test_installed_program_generates_replays_shows_and_converts(tmp_path: Path) -> None:
    g, n = tmp_path / "g.json", tmp_path / "n.json"
    r = run_program(*GEN, "--fixed", "-o", g)
    assert r.returncode == 0, r.stderr
    r = run_program("convert", g, "-o", n, "--to", "native")
    assert r.returncode == 0, r.stderr
    outs = []
    for p in (g, n):
        r = run_program("replay", p, "--moves", "NNEESSWW", "--json")
        assert r.returncode == 0, r.stderr
        outs.append(json.loads(r.stdout))
    assert outs[0] == outs[1] and len(outs[0]["moved"]) == 8
    r = run_program("show", n)
    assert r.returncode == 0 and "cave_4_20_1_2_fixed_s7" in r.stdout


# -- bad input: one line on stderr, exit status 2 -----------------------------------------------------------


def _write(tmp_path: Path, name: str, doc) -> Path:
    path = tmp_path / name
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return path


def bad_files(tmp_path: Path, example_path: Path) -> dict[str, tuple[Path, str]]:
    """Bad files by problem, each with the field its error must name."""
    good = json.loads(example_path.read_text())
    overlap = json.loads(json.dumps(good))
    overlap["board"]["tiles"][1].update(x=good["board"]["tiles"][0]["x"], y=good["board"]["tiles"][0]["y"])
    klass = json.loads(json.dumps(good))
    klass["board"]["glueRules"]["class"] = "FancyRules"
    concrete = json.loads(json.dumps(good))
    concrete["board"]["concrete"] = concrete["board"]["concrete"][:-1]
    return {
        "truncated": (_write(tmp_path, "cut.json", example_path.read_text()[:300]), "(json)"),
        "overlap": (_write(tmp_path, "overlap.json", overlap), "board.tiles[1]"),
        "glue class": (_write(tmp_path, "class.json", klass), "board.glueRules.class"),
        "concrete": (_write(tmp_path, "concrete.json", concrete), "board.concrete"),
        "unknown format": (_write(tmp_path, "other.json", {"hello": 1}), "(document)"),
        "missing": (tmp_path / "missing.json", "(file)"),
    }


BAD = ["truncated", "overlap", "glue class", "concrete", "unknown format", "missing"]


@pytest.mark.parametrize("case", BAD)
@pytest.mark.parametrize("command", ["replay", "show", "convert"])
def test_bad_files_give_one_line_naming_file_and_field(capsys, tmp_path: Path, example_path: Path, case: str, command: str) -> None:
    path, field = bad_files(tmp_path, example_path)[case]
    extra = ["-o", str(tmp_path / "out.json"), "--to", "native"] if command == "convert" else []
    code, out, err = run(capsys, command, path, *extra)
    assert code == EXIT_BAD_INPUT
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert str(path) in err and field in err
    assert not (tmp_path / "out.json").exists()


def test_bad_moves_name_the_move(capsys, example_path: Path) -> None:
    code, _, err = run(capsys, "replay", example_path, "--moves", "NEXS", "--json")
    assert code == EXIT_BAD_INPUT and err.count("\n") == 1 and "moves[2]" in err


@pytest.mark.parametrize(
    "over,option",
    [(["--size", "2"], "--size"), (["--target-size", "0"], "--target-size"), (["--glues", "40"], "--glues"),
     (["--extra", "-1"], "--extra")],
)
def test_bad_generator_options_name_the_option(capsys, over: list, option: str) -> None:
    argv = list(GEN)
    i = argv.index(over[0])
    argv[i + 1] = over[1]
    code, _, err = run(capsys, *argv)
    assert code == EXIT_BAD_INPUT and err.count("\n") == 1 and option in err


def test_unwritable_output_is_one_line(capsys, tmp_path: Path, example_path: Path) -> None:
    target = tmp_path / "no" / "such" / "dir" / "x.json"
    code, _, err = run(capsys, "convert", example_path, "-o", target, "--to", "native")
    assert code == EXIT_BAD_INPUT and err.count("\n") == 1 and str(target) in err


def test_generate_set_needs_an_output_folder(capsys) -> None:
    code, _, err = run(capsys, "generate", "--set", "instanceset1")
    assert code == EXIT_BAD_INPUT and "--set" in err and err.count("\n") == 1


def test_installed_program_reports_bad_input_in_one_line(tmp_path: Path, example_path: Path) -> None:
    files = bad_files(tmp_path, example_path)
    for case in ("truncated", "overlap"):
        path, field = files[case]
        r = run_program("replay", path, "--moves", "N", "--json")
        assert r.returncode == EXIT_BAD_INPUT
        assert r.stderr.count("\n") == 1 and str(path) in r.stderr and field in r.stderr
        assert r.stdout == ""
