"""The board editor's state without viser: a draft of a board, its edits, undo and problems.

:class:`BoardDraft` is an editable copy of an instance document, with undo
and redo and a list of the problems that keep it from being saved. It knows
nothing of the GUI, so it is tested alone; :mod:`app.viewer.editor` puts it
behind the "Edit board" folder.
"""

from __future__ import annotations

import copy

from tiltcore import formats
from tiltcore.model import Instance

Cell = tuple[int, int]
Glues = tuple[str | None, str | None, str | None, str | None]

TOOLS = ("Wall", "Erase wall", "Tile", "Remove tile", "Set glues", "Seed", "Target cell")
MAX_UNDO = 500


def _label(g: str | None) -> str:
    return "–" if g is None else g


def type_name(glues: Glues) -> str:
    """A tile type as shown in the palette: its glues N·E·S·W, ``–`` for none."""
    return "·".join(_label(g) for g in glues)


def parse_rules(text: str) -> list[tuple[str, str]]:
    """Glue rule pairs from ``"A-B, C-D"`` (either order sticks); ValueError names the bad part."""
    pairs = []
    for part in text.replace(";", ",").split(","):
        part = part.strip()
        if not part:
            continue
        bits = [b.strip() for b in part.replace("–", "-").split("-")]
        if len(bits) != 2 or not all(bits):
            raise ValueError(f"glue rules: {part!r} is not a pair such as A-B")
        pairs.append((bits[0], bits[1]))
    return pairs


class BoardDraft:
    """An instance document being edited, with undo/redo and its problems.

    Parameters
    ----------
    doc
        A native instance document (``tiltcore.formats.to_native``); it is copied.
    """

    def __init__(self, doc: dict):
        self.doc = copy.deepcopy(doc)
        self.width = int(doc["board"]["width"])
        self.height = int(doc["board"]["height"])
        self._undo: list[dict] = []
        self._redo: list[dict] = []

    @classmethod
    def of(cls, instance: Instance) -> "BoardDraft":
        """A draft of an instance (its tiles where the instance has them)."""
        return cls(formats.to_native(instance))

    @classmethod
    def blank(cls, width: int, height: int) -> "BoardDraft":
        """An empty board with a wall all round: no tiles, no target yet."""
        if width < 3 or height < 3:
            raise ValueError(f"a blank board is at least 3x3, got {width}x{height}")
        rows = ["#" * width] + ["#" + "." * (width - 2) + "#" for _ in range(height - 2)] + ["#" * width]
        return cls({"format": "tilt", "version": 1, "name": f"blank {width}x{height}",
                    "board": {"width": width, "height": height, "rows": rows},
                    "glue_rules": {"pairs": [], "reflexive": False}, "tiles": [], "target": []})

    # -- reading -------------------------------------------------------------------------
    @property
    def rows(self) -> list[str]:
        """The board's rows, ``#`` for a wall and ``.`` for an open cell."""
        return self.doc["board"]["rows"]

    @property
    def tiles(self) -> list[dict]:
        """The tiles as native documents hold them (``x``, ``y``, ``glues``, ``fixed``)."""
        return self.doc["tiles"]

    @property
    def target(self) -> list[list[int]]:
        """The target's cells as ``[x, y]`` pairs."""
        return self.doc["target"]

    def inside(self, x: int, y: int) -> bool:
        """True if (x, y) is a cell of the board."""
        return 0 <= x < self.width and 0 <= y < self.height

    def is_wall(self, x: int, y: int) -> bool:
        """True for a wall cell (and anything outside the board)."""
        return not self.inside(x, y) or self.rows[y][x] == "#"

    def tile_at(self, x: int, y: int) -> int | None:
        """The index of the tile on (x, y), or None."""
        return next((i for i, t in enumerate(self.tiles) if t["x"] == x and t["y"] == y), None)

    def kinds(self) -> list[Glues]:
        """The tile types on the board, in order of first appearance."""
        return list(dict.fromkeys(tuple(t["glues"]) for t in self.tiles))

    def rules_text(self) -> str:
        """The glue rules as typed in the editor: ``A-B, C-D``."""
        return ", ".join(f"{a}-{b}" for a, b in self.doc["glue_rules"]["pairs"])

    def problems(self) -> list[tuple[str, list[Cell]]]:
        """What keeps the draft from being a board, each with the cells concerned."""
        out: list[tuple[str, list[Cell]]] = []
        on_wall = [(t["x"], t["y"]) for t in self.tiles if self.is_wall(t["x"], t["y"])]
        if on_wall:
            out.append((f"{len(on_wall)} tile{'s' * (len(on_wall) > 1)} on a wall", on_wall))
        cells = {(int(c[0]), int(c[1])) for c in self.target}
        if not cells:
            out.append(("no target cells: paint some with the Target cell tool", []))
        walls = sorted(c for c in cells if self.is_wall(*c))
        if walls:
            out.append((f"{len(walls)} target cell{'s' * (len(walls) > 1)} on a wall", walls))
        if cells and not _connected(cells):
            out.append(("the target is not connected (cells must touch edge to edge)", sorted(cells)))
        if len(cells) > len(self.tiles):
            out.append((f"{len(cells)} target cells but only {len(self.tiles)} tiles", []))
        seeds = [(t["x"], t["y"]) for t in self.tiles if t.get("fixed")]
        if seeds and cells and seeds[0] not in cells:
            out.append(("the fixed seed is not on a target cell, so the target can never form", seeds))
        return out

    def instance(self) -> Instance:
        """The draft as an instance (raises ``FormatError`` with the field if it is not one)."""
        return formats.from_data(copy.deepcopy(self.doc))

    # -- editing -------------------------------------------------------------------------
    def _save(self) -> None:
        self._undo.append(copy.deepcopy(self.doc))
        del self._undo[:-MAX_UNDO]
        self._redo.clear()

    def _target_changed(self) -> None:
        # The reference format's target tiles follow the old target; they no longer say anything.
        self.doc.pop("target_tiles", None)

    def apply(self, tool: str, cells: list[Cell], glues: Glues = (None, None, None, None)) -> bool:
        """Apply a tool to cells (one undo step for all); False if nothing changed."""
        before = copy.deepcopy(self.doc)
        changed = False
        for x, y in cells:
            if not self.inside(x, y):
                continue
            changed |= self._apply_one(tool, x, y, glues, first=len(cells) == 1)
        if changed:
            self._undo.append(before)
            del self._undo[:-MAX_UNDO]
            self._redo.clear()
        return changed

    def _apply_one(self, tool: str, x: int, y: int, glues: Glues, first: bool) -> bool:
        rows = self.rows
        if tool in ("Wall", "Erase wall"):
            ch = "#" if tool == "Wall" else "."
            if rows[y][x] == ch:
                return False
            rows[y] = rows[y][:x] + ch + rows[y][x + 1:]
            return True
        i = self.tile_at(x, y)
        if tool == "Tile":
            if i is not None:
                if tuple(self.tiles[i]["glues"]) == tuple(glues):
                    return False
                self.tiles[i]["glues"] = list(glues)
                return True
            self.tiles.append({"x": x, "y": y, "glues": list(glues)})
            self._target_changed()
            return True
        if tool == "Remove tile":
            if i is None:
                return False
            del self.tiles[i]
            self._target_changed()
            return True
        if tool == "Set glues":
            if i is None or tuple(self.tiles[i]["glues"]) == tuple(glues):
                return False
            self.tiles[i]["glues"] = list(glues)
            return True
        if tool == "Seed":
            if i is None:
                return False
            was = bool(self.tiles[i].get("fixed"))
            for t in self.tiles:
                t.pop("fixed", None)
            if not was:  # a click on the seed clears it; on another tile, moves it there
                self.tiles[i]["fixed"] = True
            return True
        if tool == "Target cell":
            cell = [x, y]
            if cell in self.target:
                if not first:  # a rectangle paints; a single click toggles
                    return False
                self.target.remove(cell)
            else:
                self.target.append(cell)
            self._target_changed()
            return True
        raise ValueError(f"tool: {tool!r} is not one of {', '.join(TOOLS)}")

    def retype(self, old: Glues, new: Glues) -> bool:
        """Give every tile of type ``old`` the glues ``new`` (one edit); False if none changed."""
        hits = [t for t in self.tiles if tuple(t["glues"]) == tuple(old)]
        if not hits or tuple(old) == tuple(new):
            return False
        self._save()
        for t in hits:
            t["glues"] = list(new)
        return True

    def set_rules(self, pairs: list[tuple[str, str]], reflexive: bool) -> bool:
        """Replace the glue rules (pairs stick in both orders); False if unchanged."""
        new = {"pairs": [list(p) for p in pairs], "reflexive": bool(reflexive)}
        if new == self.doc["glue_rules"]:
            return False
        self._save()
        self.doc["glue_rules"] = new
        return True

    def set_name(self, name: str) -> None:
        """Name the board (not an edit: it is not undone)."""
        self.doc["name"] = name

    def undo(self) -> bool:
        """Take back the last edit; False if there is none."""
        if not self._undo:
            return False
        self._redo.append(self.doc)
        self.doc = self._undo.pop()
        return True

    def redo(self) -> bool:
        """Make again the last edit taken back; False if there is none."""
        if not self._redo:
            return False
        self._undo.append(self.doc)
        self.doc = self._redo.pop()
        return True

    @property
    def can_undo(self) -> bool:
        """True if there is an edit to take back."""
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        """True if there is an edit taken back to make again."""
        return bool(self._redo)


def _connected(cells: set[Cell]) -> bool:
    start = next(iter(cells))
    seen, todo = {start}, [start]
    while todo:
        x, y = todo.pop()
        for n in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
            if n in cells and n not in seen:
                seen.add(n)
                todo.append(n)
    return len(seen) == len(cells)
