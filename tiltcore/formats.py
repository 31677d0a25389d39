"""Instance files: the native format (versioned) and the 2023 reference format.

Both are JSON; :func:`load` tells them apart by their content. Every problem
is raised as :class:`FormatError` naming the field, so the CLI and the API
can report it in one line.

Native format, version 1::

    {"format": "tilt", "version": 1, "name": "...",
     "board": {"width": 5, "height": 3, "rows": ["..#..", ".....", "#...."]},
     "glue_rules": {"pairs": [["A", "B"]], "reflexive": false},
     "tiles": [{"x": 0, "y": 1, "glues": ["A", null, null, "B"],
                "fixed": true, "color": "#ff0000"}],
     "target": [[0, 1], [1, 1]],
     "target_tiles": [...optional, as tiles...],
     "meta": {...optional: generator parameters...}}

``rows[y][x]`` is ``#`` for a blocked cell and ``.`` for an open one.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from .model import Board, GlueRules, Instance, InstanceError, Tile

NATIVE_VERSION = 1
DEFAULT_COLOR = "#FFFF00"


class FormatError(ValueError):
    """A file that cannot be read as an instance; ``field`` says where."""

    def __init__(self, field: str, problem: str, source: str | None = None):
        self.field = field
        self.problem = problem
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{field}: {problem}")


# -- detection and entry points ------------------------------------------------


def detect(data: Any) -> str:
    """``"native"`` or ``"reference"`` by the document's shape."""
    if isinstance(data, dict):
        if data.get("format") == "tilt":
            return "native"
        if "board" in data and "target_shape" in data:
            return "reference"
        if "instance" in data and isinstance(data["instance"], dict) and "target_shape" in data["instance"]:
            return "reference"
    raise FormatError("(document)", "unknown format: expected a native tilt file or a 2023 reference instance")


def from_data(data: Any, source: str | None = None) -> Instance:
    """An instance from parsed JSON of either format."""
    try:
        kind = detect(data)
        return from_native(data) if kind == "native" else from_reference(data)
    except FormatError as e:
        raise FormatError(e.field, e.problem, source) from None
    except InstanceError as e:
        raise FormatError(e.field, e.problem, source) from None


def loads(text: str | bytes, source: str | None = None) -> Instance:
    """An instance from JSON text of either format, told apart by content.

    Parameters
    ----------
    text : str or bytes
        A native tilt document or a 2023 reference instance.
    source : str, optional
        Where the text came from, for error messages.

    Returns
    -------
    Instance

    Raises
    ------
    FormatError
        With ``field`` and ``problem`` naming what is wrong.
    """
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise FormatError("(json)", f"not valid JSON: {e.msg} at line {e.lineno} column {e.colno}", source) from None
    except UnicodeDecodeError:
        raise FormatError("(json)", "not UTF-8 text", source) from None
    return from_data(data, source)


def load(path: str | Path) -> Instance:
    """An instance from a file of either format (see :func:`loads`).

    Raises
    ------
    FormatError
        For an unreadable file too, with the path as its source.
    """
    p = Path(path)
    try:
        text = p.read_bytes()
    except OSError as e:
        raise FormatError("(file)", e.strerror or str(e), str(p)) from None
    return loads(text, str(p))


def dumps(inst: Instance, to: str = "native", indent: int | None = None) -> str:
    """The instance as JSON text.

    Parameters
    ----------
    inst : Instance
    to : {"native", "reference"}
        The versioned native format, or the 2023 reference format.
    indent : int, optional
        Pretty-print with this indent; compact by default.

    Returns
    -------
    str
        Text that :func:`loads` reads back to an equal instance.
    """
    data = to_native(inst) if to == "native" else to_reference(inst)
    return json.dumps(data, indent=indent, separators=None if indent else (",", ":"))


def save(inst: Instance, path: str | Path, to: str = "native") -> None:
    """Write the instance to ``path`` in format ``to`` (see :func:`dumps`)."""
    Path(path).write_text(dumps(inst, to, indent=None if to == "reference" else 1) + "\n")


# -- small readers that name the field -----------------------------------------


def _get(d: Any, key: str, where: str) -> Any:
    if not isinstance(d, dict):
        raise FormatError(where, "expected an object")
    if key not in d:
        raise FormatError(f"{where}.{key}" if where else key, "missing")
    return d[key]


def _int(v: Any, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise FormatError(where, f"expected an integer, got {json.dumps(v)[:40]}")
    return v


def _list(v: Any, where: str) -> list:
    if not isinstance(v, list):
        raise FormatError(where, "expected a list")
    return v


def _glues(v: Any, where: str) -> tuple:
    v = _list(v, where)
    if len(v) != 4:
        raise FormatError(where, f"expected four glues (N, E, S, W), got {len(v)}")
    for g in v:
        if g is not None and not isinstance(g, str):
            raise FormatError(where, f"a glue is a string or null, got {json.dumps(g)[:40]}")
    return tuple(v)


def _color(v: Any, where: str) -> str | None:
    if v is not None and not isinstance(v, str):
        raise FormatError(where, "a colour is a string")
    return v


def _rules(pairs: Any, where: str) -> list:
    out = []
    for i, pair in enumerate(_list(pairs, where)):
        if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(g, str) for g in pair)):
            raise FormatError(f"{where}[{i}]", "a rule is a pair of two glue labels")
        out.append(pair)
    return out


# -- native ----------------------------------------------------------------------


def from_native(data: dict) -> Instance:
    version = data.get("version")
    if version != NATIVE_VERSION:
        raise FormatError("version", f"unsupported native format version {json.dumps(version)}; this reads {NATIVE_VERSION}")
    b = _get(data, "board", "")
    width, height = _board_size(b)
    rows = _list(_get(b, "rows", "board"), "board.rows")
    if len(rows) != height:
        raise FormatError("board.rows", f"{len(rows)} rows for height {height}")
    blocked = np.zeros((height, width), dtype=bool)
    for y, row in enumerate(rows):
        if not isinstance(row, str) or len(row) != width:
            raise FormatError(f"board.rows[{y}]", f"expected a string of {width} characters")
        bad = set(row) - {"#", "."}
        if bad:
            raise FormatError(f"board.rows[{y}]", f"unknown cell character {sorted(bad)[0]!r} (use '#' or '.')")
        blocked[y] = [c == "#" for c in row]
    gr = data.get("glue_rules", {"pairs": [], "reflexive": False})
    if not isinstance(gr, dict):
        raise FormatError("glue_rules", "expected an object")
    reflexive = gr.get("reflexive", False)
    if not isinstance(reflexive, bool):
        raise FormatError("glue_rules.reflexive", "expected true or false")
    rules = GlueRules.of(_rules(gr.get("pairs", []), "glue_rules.pairs"), reflexive)
    tiles = tuple(_native_tile(t, f"tiles[{i}]") for i, t in enumerate(_list(_get(data, "tiles", ""), "tiles")))
    target = []
    for i, c in enumerate(_list(_get(data, "target", ""), "target")):
        if not (isinstance(c, list) and len(c) == 2):
            raise FormatError(f"target[{i}]", "a cell is [x, y]")
        target.append((_int(c[0], f"target[{i}][0]"), _int(c[1], f"target[{i}][1]")))
    target_tiles = tuple(
        _native_tile(t, f"target_tiles[{i}]") for i, t in enumerate(_list(data.get("target_tiles", []), "target_tiles"))
    )
    meta = data.get("meta", {})
    if not isinstance(meta, dict):
        raise FormatError("meta", "expected an object")
    name = data.get("name")
    if name is not None and not isinstance(name, str):
        raise FormatError("name", "expected a string")
    return Instance(Board(width, height, blocked), tiles, rules, tuple(target), name, target_tiles, meta)


def _native_tile(t: Any, where: str) -> Tile:
    x = _int(_get(t, "x", where), f"{where}.x")
    y = _int(_get(t, "y", where), f"{where}.y")
    glues = _glues(t.get("glues", [None] * 4), f"{where}.glues")
    fixed = t.get("fixed", False)
    if not isinstance(fixed, bool):
        raise FormatError(f"{where}.fixed", "expected true or false")
    return Tile(x, y, glues, fixed, _color(t.get("color"), f"{where}.color"))


def to_native(inst: Instance) -> dict:
    b = inst.board
    out: dict[str, Any] = {"format": "tilt", "version": NATIVE_VERSION}
    if inst.name is not None:
        out["name"] = inst.name
    out["board"] = {
        "width": b.width,
        "height": b.height,
        "rows": ["".join("#" if c else "." for c in row) for row in b.blocked],
    }
    out["glue_rules"] = {"pairs": inst.glue_rules.sorted_pairs(), "reflexive": inst.glue_rules.reflexive}
    out["tiles"] = [_native_tile_out(t) for t in inst.tiles]
    out["target"] = [[x, y] for x, y in inst.target]
    if inst.target_tiles:
        out["target_tiles"] = [_native_tile_out(t) for t in inst.target_tiles]
    if inst.meta:
        out["meta"] = inst.meta
    return out


def _native_tile_out(t: Tile) -> dict:
    d: dict[str, Any] = {"x": t.x, "y": t.y, "glues": list(t.glues)}
    if t.fixed:
        d["fixed"] = True
    if t.color is not None:
        d["color"] = t.color
    return d


# -- the 2023 reference format -------------------------------------------------------


def from_reference(data: dict) -> Instance:
    if "instance" in data and "board" not in data:
        data = data["instance"]
    b = _get(data, "board", "")
    width, height = _board_size(b)
    concrete = _list(_get(b, "concrete", "board"), "board.concrete")
    if len(concrete) != width:
        raise FormatError("board.concrete", f"expected {width} columns (concrete[x][y]), got {len(concrete)}")
    blocked = np.zeros((height, width), dtype=bool)
    for x, col in enumerate(concrete):
        if not isinstance(col, list) or len(col) != height:
            raise FormatError(f"board.concrete[{x}]", f"expected a list of {height} booleans")
        for y, v in enumerate(col):
            if not isinstance(v, bool):
                raise FormatError(f"board.concrete[{x}][{y}]", "expected true or false")
            blocked[y, x] = v
    gr = _get(b, "glueRules", "board")
    cls = _get(gr, "class", "board.glueRules")
    if cls not in ("GlueRules", "ReflexiveGlueRules"):
        raise FormatError("board.glueRules.class", f"unknown glue-rule class {json.dumps(cls)[:40]} (GlueRules or ReflexiveGlueRules)")
    rules = GlueRules.of(_rules(gr.get("rules", []), "board.glueRules.rules"), cls == "ReflexiveGlueRules")
    fixed_cells = set()
    if b.get("fixed_tiles", None) == []:
        raise FormatError("board.fixed_tiles", "empty: a board with a seed names its position; omit the field for none")
    for i, c in enumerate(_list(b.get("fixed_tiles", []), "board.fixed_tiles")):
        if not (isinstance(c, list) and len(c) == 2):
            raise FormatError(f"board.fixed_tiles[{i}]", "a fixed tile is given by its position [x, y]")
        fixed_cells.add((_int(c[0], f"board.fixed_tiles[{i}][0]"), _int(c[1], f"board.fixed_tiles[{i}][1]")))
    tiles = []
    for i, t in enumerate(_list(_get(b, "tiles", "board"), "board.tiles")):
        tiles.append(_reference_tile(t, f"board.tiles[{i}]", fixed_cells))
    cells = {t.cell for t in tiles}
    for c in sorted(fixed_cells - cells):
        raise FormatError("board.fixed_tiles", f"no tile stands at fixed position {list(c)}")
    ts = _get(data, "target_shape", "")
    target_tiles = tuple(
        _reference_tile(t, f"target_shape.tiles[{i}]", set())
        for i, t in enumerate(_list(_get(ts, "tiles", "target_shape"), "target_shape.tiles"))
    )
    target = tuple(t.cell for t in target_tiles)
    name = data.get("name")
    if name is not None and not isinstance(name, str):
        raise FormatError("name", "expected a string")
    meta = data.get("meta", {})
    if not isinstance(meta, dict):
        raise FormatError("meta", "expected an object")
    try:
        return Instance(Board(width, height, blocked), tuple(tiles), rules, target, name, target_tiles, meta)
    except InstanceError as e:
        field = e.field.replace("tiles[", "board.tiles[", 1) if e.field.startswith("tiles[") else e.field
        field = "target_shape.tiles" if field == "target" else field
        raise FormatError(field, e.problem) from None


def _reference_tile(t: Any, where: str, fixed_cells: set) -> Tile:
    x = _int(_get(t, "x", where), f"{where}.x")
    y = _int(_get(t, "y", where), f"{where}.y")
    glues = _glues(_get(t, "glues", where), f"{where}.glues")
    if t.get("is_concrete", False) not in (False, "False"):
        raise FormatError(f"{where}.is_concrete", "concrete tiles are not supported; mark the cell in board.concrete")
    return Tile(x, y, glues, (x, y) in fixed_cells, _color(t.get("color", DEFAULT_COLOR), f"{where}.color"))


def to_reference(inst: Instance) -> dict:
    b = inst.board
    board: dict[str, Any] = {
        "width": b.width,
        "height": b.height,
        "concrete": [[bool(b.blocked[y, x]) for y in range(b.height)] for x in range(b.width)],
        "tiles": [_reference_tile_out(t) for t in inst.tiles],
        "glueRules": {
            "rules": _ordered_pairs(inst.glue_rules),
            "class": "ReflexiveGlueRules" if inst.glue_rules.reflexive else "GlueRules",
        },
    }
    fixed = [[t.x, t.y] for t in inst.tiles if t.fixed]
    if fixed:
        board["fixed_tiles"] = fixed
    target_tiles = inst.target_tiles or tuple(Tile(x, y) for x, y in inst.target)
    by_cell = {t.cell: t for t in target_tiles}
    target = [by_cell.get(c, Tile(*c)) for c in inst.target]
    out: dict[str, Any] = {"board": board, "target_shape": {"tiles": [_reference_tile_out(t) for t in target]}}
    # The reference reader ignores other keys; these keep our round trip lossless.
    if inst.name is not None:
        out["name"] = inst.name
    if inst.meta:
        out["meta"] = inst.meta
    return out


def _ordered_pairs(rules: GlueRules) -> list[list[str]]:
    """Each pair in both orders, as the reference code stores its rules."""
    out = []
    for a, b in rules.sorted_pairs():
        out.append([a, b])
        if a != b:
            out.append([b, a])
    return out


def _reference_tile_out(t: Tile) -> dict:
    return {"x": t.x, "y": t.y, "color": t.color or DEFAULT_COLOR, "glues": list(t.glues), "is_concrete": False}


MAX_SIDE = 1000


def _board_size(b: Any) -> tuple[int, int]:
    """``board.width`` and ``board.height``, checked."""
    width = _int(_get(b, "width", "board"), "board.width")
    height = _int(_get(b, "height", "board"), "board.height")
    _check_size(width, height)
    return width, height


def _check_size(width: int, height: int) -> None:
    if width < 1 or height < 1:
        raise FormatError("board", f"size {width}x{height} must be at least 1x1")
    if width > MAX_SIDE or height > MAX_SIDE:
        raise FormatError("board", f"size {width}x{height} exceeds {MAX_SIDE} cells per side")
