"""Instance files: both formats round-trip, content detection, one clear error per problem."""

from __future__ import annotations

import copy
import dataclasses
import json
from pathlib import Path

import pytest

from tiltcore import formats
from tiltcore.formats import FormatError
from tiltcore.model import Board, GlueRules, Instance, Tile


def normalized(ref: dict) -> dict:
    """A reference document with its rule list sorted (the order carries no meaning)."""
    out = copy.deepcopy(ref)
    if "instance" in out and "board" not in out:
        out = out["instance"]
    out["board"]["glueRules"]["rules"] = sorted(out["board"]["glueRules"]["rules"])
    return out


def same_instance(a: Instance, b: Instance) -> None:
    assert a == b
    assert a.tiles == b.tiles  # order and colours too
    assert a.target == b.target
    assert (a.name, a.meta, a.target_tiles) == (b.name, b.meta, b.target_tiles)


# -- round trips over the data files ------------------------------------------------------


def _check_round_trips(doc: dict) -> None:
    inst = formats.from_data(doc)
    ref = formats.to_reference(inst)
    assert normalized(ref) == normalized(doc), "reading and writing the reference format changes it"
    native = formats.to_native(inst)
    back = formats.from_data(json.loads(json.dumps(native)))
    same_instance(back, inst)
    assert formats.to_reference(back) == ref, "reference -> native -> reference differs"
    assert formats.to_native(formats.from_data(json.loads(json.dumps(ref)))) == native


def test_instance_files_round_trip_through_both_formats(instance_file: Path) -> None:
    _check_round_trips(json.loads(instance_file.read_text()))


def test_trace_instances_round_trip_through_both_formats(trace: dict) -> None:
    _check_round_trips(trace["instance"])


def test_files_on_disk_round_trip(tmp_path: Path, example_path: Path) -> None:
    inst = formats.load(example_path)
    for to in ("native", "reference"):
        path = tmp_path / f"x.{to}.json"
        formats.save(inst, path, to=to)
        assert formats.detect(json.loads(path.read_text())) == to
        same_instance(formats.load(path), inst)


def test_seed_survives_both_formats(seed_trace_path: Path) -> None:
    inst = formats.from_data(json.loads(seed_trace_path.read_text())["instance"])
    assert inst.has_seed
    ref = formats.to_reference(inst)
    assert ref["board"]["fixed_tiles"] == [[inst.seed.x, inst.seed.y]]
    assert formats.from_data(formats.to_native(inst)).seed == inst.seed


def test_reference_output_has_what_the_reference_reader_needs(example_path: Path) -> None:
    ref = formats.to_reference(formats.load(example_path))
    b = ref["board"]
    assert set(b) >= {"width", "height", "concrete", "tiles", "glueRules"}
    assert len(b["concrete"]) == b["width"] and all(len(c) == b["height"] for c in b["concrete"])
    for t in b["tiles"] + ref["target_shape"]["tiles"]:
        assert set(t) >= {"x", "y", "color", "glues"} and len(t["glues"]) == 4
    assert b["glueRules"]["class"] == "GlueRules"  # the example's rules are plain ones
    inst = formats.load(example_path)
    reflexive = dataclasses.replace(inst, glue_rules=dataclasses.replace(inst.glue_rules, reflexive=True))
    assert formats.to_reference(reflexive)["board"]["glueRules"]["class"] == "ReflexiveGlueRules"
    rules = {tuple(r) for r in b["glueRules"]["rules"]}
    assert all((r[1], r[0]) in rules for r in rules), "each rule is written in both orders"


def test_native_rows_put_blocked_cells_where_concrete_has_them(example_path: Path) -> None:
    doc = json.loads(example_path.read_text())
    native = formats.to_native(formats.from_data(doc))
    concrete = doc["board"]["concrete"]
    for y, row in enumerate(native["board"]["rows"]):
        assert row == "".join("#" if concrete[x][y] else "." for x in range(len(row)))


def test_reflexive_class_maps_to_reflexive_rules() -> None:
    doc = reference_doc()
    doc["board"]["glueRules"]["class"] = "ReflexiveGlueRules"
    inst = formats.from_data(doc)
    assert inst.glue_rules.reflexive
    assert formats.to_native(inst)["glue_rules"]["reflexive"] is True
    assert formats.to_reference(inst)["board"]["glueRules"]["class"] == "ReflexiveGlueRules"


# -- detection --------------------------------------------------------------------------------


def test_detect_tells_the_formats_apart() -> None:
    ref = reference_doc()
    assert formats.detect(ref) == "reference"
    assert formats.detect({"instance": ref}) == "reference"
    assert formats.detect(formats.to_native(formats.from_data(ref))) == "native"


def test_trace_files_are_read_as_their_instance(conformance_file: Path) -> None:
    trace = json.loads(conformance_file.read_text())
    assert formats.load(conformance_file) == formats.from_data(trace["instance"])


# -- bad input ------------------------------------------------------------------------------------


def reference_doc(seed: bool = False) -> dict:
    """A small valid reference document: 4x3, one blocked cell at (3, 0), two tiles."""
    concrete = [[False] * 3 for _ in range(4)]
    concrete[3][0] = True
    board = {
        "width": 4,
        "height": 3,
        "concrete": concrete,
        "tiles": [
            {"x": 0, "y": 0, "color": "#ff0000", "glues": ["A", "A", "A", "A"], "is_concrete": False},
            {"x": 2, "y": 2, "color": "#00ff00", "glues": ["A", None, "A", "A"], "is_concrete": False},
        ],
        "glueRules": {"rules": [["A", "A"]], "class": "GlueRules"},
    }
    if seed:
        board["fixed_tiles"] = [[0, 0]]
    target = [{"x": 0, "y": 0, "color": "#808080", "glues": [None] * 4, "is_concrete": False},
              {"x": 1, "y": 0, "color": "#808080", "glues": [None] * 4, "is_concrete": False}]
    return {"board": board, "target_shape": {"tiles": target}}


def native_doc() -> dict:
    return formats.to_native(formats.from_data(reference_doc()))


def _tile(doc: dict, i: int) -> dict:
    return doc["board"]["tiles"][i]


REFERENCE_CASES = {
    "overlapping tiles": (lambda d: _tile(d, 1).update(x=0, y=0), "board.tiles[1]", "overlaps"),
    "tile on a blocked cell": (lambda d: _tile(d, 1).update(x=3, y=0), "board.tiles[1]", "blocked"),
    "tile off the board": (lambda d: _tile(d, 1).update(x=4), "board.tiles[1]", "off the"),
    "tile at a negative position": (lambda d: _tile(d, 1).update(y=-1), "board.tiles[1]", "off the"),
    "target cell off the board": (lambda d: d["target_shape"]["tiles"][1].update(x=9), "target_shape.tiles", "off the"),
    "target on a blocked cell": (lambda d: d["target_shape"]["tiles"][1].update(x=3), "target_shape.tiles", "blocked"),
    "target not connected": (lambda d: d["target_shape"]["tiles"][1].update(x=2), "target_shape.tiles", "not connected"),
    "empty target": (lambda d: d["target_shape"].update(tiles=[]), "target_shape.tiles", "no cells"),
    "seed outside the target": (lambda d: d["board"].update(fixed_tiles=[[2, 2]]), "board.tiles[1]", "outside the target"),
    "seed where no tile stands": (lambda d: d["board"].update(fixed_tiles=[[1, 1]]), "board.fixed_tiles", "no tile"),
    "too few concrete columns": (lambda d: d["board"]["concrete"].pop(), "board.concrete", "columns"),
    "concrete column too short": (lambda d: d["board"]["concrete"][1].pop(), "board.concrete[1]", "3 booleans"),
    "concrete not booleans": (lambda d: d["board"]["concrete"][0].__setitem__(0, 1), "board.concrete[0][0]", "true or false"),
    "unknown glue-rule class": (lambda d: d["board"]["glueRules"].update({"class": "Magic"}), "board.glueRules.class", "unknown"),
    "rule not a pair": (lambda d: d["board"]["glueRules"].update(rules=[["A"]]), "board.glueRules.rules[0]", "pair"),
    "width not an integer": (lambda d: d["board"].update(width="4"), "board.width", "integer"),
    "height missing": (lambda d: d["board"].pop("height"), "board.height", "missing"),
    "tile x a float": (lambda d: _tile(d, 0).update(x=0.5), "board.tiles[0].x", "integer"),
    "three glues": (lambda d: _tile(d, 0).update(glues=["A", "A", "A"]), "board.tiles[0].glues", "four glues"),
    "glue a number": (lambda d: _tile(d, 0).update(glues=["A", 1, "A", "A"]), "board.tiles[0].glues", "string or null"),
    "tiles not a list": (lambda d: d["board"].update(tiles={}), "board.tiles", "list"),
    "tile not an object": (lambda d: d["board"]["tiles"].__setitem__(0, 7), "board.tiles[0]", "object"),
    "board of zero width": (lambda d: d["board"].update(width=0), "board", "at least 1x1"),
    "colour not a string": (lambda d: _tile(d, 0).update(color=5), "board.tiles[0].color", "string"),
}


@pytest.mark.parametrize("case", list(REFERENCE_CASES), ids=list(REFERENCE_CASES))
def test_bad_reference_input_names_the_field(case: str) -> None:
    mutate, field, words = REFERENCE_CASES[case]
    doc = reference_doc(seed=True)
    if case.startswith("seed"):
        doc["board"].pop("fixed_tiles")
    mutate(doc)
    with pytest.raises(FormatError) as e:
        formats.from_data(doc, source="bad.json")
    assert e.value.field == field
    assert words in e.value.problem
    assert str(e.value).startswith(f"bad.json: {field}: ")


NATIVE_CASES = {
    "unsupported version": (lambda d: d.update(version=2), "version", "unsupported"),
    "rows of the wrong count": (lambda d: d["board"]["rows"].pop(), "board.rows", "rows for height"),
    "row of the wrong length": (lambda d: d["board"]["rows"].__setitem__(1, "..."), "board.rows[1]", "4 characters"),
    "unknown cell character": (lambda d: d["board"]["rows"].__setitem__(1, "..x."), "board.rows[1]", "unknown cell"),
    "overlapping tiles": (lambda d: d["tiles"][1].update(x=0, y=0), "tiles[1]", "overlaps"),
    "tile on a blocked cell": (lambda d: d["tiles"][0].update(x=3), "tiles[0]", "blocked"),
    "target not connected": (lambda d: d.update(target=[[0, 0], [2, 0]]), "target", "not connected"),
    "target cell malformed": (lambda d: d.update(target=[[0, 0, 1]]), "target[0]", "[x, y]"),
    "target cell off the board": (lambda d: d.update(target=[[0, 5]]), "target", "off the"),
    "tiles missing": (lambda d: d.pop("tiles"), "tiles", "missing"),
    "fixed not a boolean": (lambda d: d["tiles"][0].update(fixed="yes"), "tiles[0].fixed", "true or false"),
    "seed outside the target": (lambda d: d["tiles"][1].update(fixed=True), "tiles[1]", "outside the target"),
    "reflexive not a boolean": (lambda d: d["glue_rules"].update(reflexive=1), "glue_rules.reflexive", "true or false"),
    "meta not an object": (lambda d: d.update(meta=[]), "meta", "object"),
    "name not a string": (lambda d: d.update(name=3), "name", "string"),
}


@pytest.mark.parametrize("case", list(NATIVE_CASES), ids=list(NATIVE_CASES))
def test_bad_native_input_names_the_field(case: str) -> None:
    mutate, field, words = NATIVE_CASES[case]
    doc = native_doc()
    mutate(doc)
    with pytest.raises(FormatError) as e:
        formats.from_data(doc)
    assert e.value.field == field
    assert words in e.value.problem


@pytest.mark.parametrize(
    "text,field",
    [
        ('{"board": {"width": 4, "height"', "(json)"),
        ("", "(json)"),
        (b"\xff\xfe{}", "(json)"),
        ("[1, 2]", "(document)"),
        ('{"format": "other"}', "(document)"),
        ("null", "(document)"),
    ],
    ids=["truncated", "empty", "not utf-8", "a list", "unknown format", "null"],
)
def test_unreadable_documents_name_json_or_document(text, field: str) -> None:
    with pytest.raises(FormatError) as e:
        formats.loads(text, source="in.json")
    assert e.value.field == field
    assert str(e.value).startswith("in.json: ")


def test_truncated_file_error_names_the_file(tmp_path: Path, example_path: Path) -> None:
    path = tmp_path / "cut.json"
    path.write_text(example_path.read_text()[:500])
    with pytest.raises(FormatError) as e:
        formats.load(path)
    assert e.value.source == str(path) and e.value.field == "(json)"
    assert "not valid JSON" in str(e.value)


def test_missing_file_is_a_format_error(tmp_path: Path) -> None:
    with pytest.raises(FormatError) as e:
        formats.load(tmp_path / "nope.json")
    assert e.value.field == "(file)"


def test_errors_are_one_line() -> None:
    for mutate, _, _ in REFERENCE_CASES.values():
        doc = reference_doc()
        try:
            mutate(doc)
            formats.from_data(doc)
        except FormatError as e:
            assert "\n" not in str(e)


# -- writing ----------------------------------------------------------------------------------


def test_to_native_is_compact_and_versioned() -> None:
    inst = Instance(Board.open(3, 2), (Tile(0, 0, ("A", None, None, None), fixed=True),), GlueRules.of([("A", "B")]),
                    ((0, 0),), name="tiny", meta={"seed": 1})
    doc = formats.to_native(inst)
    assert doc["format"] == "tilt" and doc["version"] == formats.NATIVE_VERSION
    assert doc["board"]["rows"] == ["...", "..."]
    assert doc["tiles"] == [{"x": 0, "y": 0, "glues": ["A", None, None, None], "fixed": True}]
    assert doc["glue_rules"] == {"pairs": [["A", "B"]], "reflexive": False}
    assert doc["name"] == "tiny" and doc["meta"] == {"seed": 1}


def test_reference_output_keeps_name_and_meta_as_extra_keys() -> None:
    inst = formats.from_data(reference_doc())
    inst = Instance(inst.board, inst.tiles, inst.glue_rules, inst.target, "n1", inst.target_tiles, {"k": 1})
    ref = formats.to_reference(inst)
    assert ref["name"] == "n1" and ref["meta"] == {"k": 1}
    same_instance(formats.from_data(ref), inst)


def test_documented_examples_load() -> None:
    """The two complete examples in docs/formats.md are valid files of their formats."""
    repo = Path(__file__).resolve().parents[1]  # several conftest modules share that name
    text = (repo / "docs" / "formats.md").read_text()
    blocks = text.split("```json\n")[1:3]
    docs = [json.loads(b.split("```", 1)[0]) for b in blocks]
    native, ref = (formats.from_data(d) for d in docs)
    assert formats.detect(docs[0]) == "native" and formats.detect(docs[1]) == "reference"
    assert native.board == ref.board
    assert native.seed.cell == ref.seed.cell == (0, 0)
