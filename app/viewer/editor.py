"""The board editor: walls, tiles, glues, the seed, the target and glue rules, with undo.

:class:`BoardDraft` is the editor's state without viser (tested alone): an
editable copy of an instance document, with undo and redo and a list of the
problems that keep it from being saved. :class:`EditorPanel` is the
"Edit board" folder of one tab: clicks on the scene apply the chosen tool to
the cell under the pointer, a shift-drag applies it to every cell of the
rectangle, and "Save as new board" stores the draft through the API as a new
board made in the editor (the board it came from named as its origin), so
jobs of the old board stay valid.
"""

from __future__ import annotations

import copy
import html
import math
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

from tiltcore import formats
from tiltcore.model import Instance

from .api import ServiceError
from .scene import (_MARK_OFFSET, _MARK_SCALE, EDGE, EDGE_SIZE, FLOOR, GLUE_PALETTE, SEED, TARGET_FILL,
                    TARGET_LINE, TILE_PALETTE, TILE_SIZE, WALL, albedo, box_mesh, disk_mesh, fit_camera,
                    palette_color)

if TYPE_CHECKING:
    from .session import Session

Cell = tuple[int, int]
Glues = tuple[str | None, str | None, str | None, str | None]

TOOLS = ("Wall", "Erase wall", "Tile", "Remove tile", "Set glues", "Seed", "Target cell")
PROBLEM = (235, 60, 60)
NEW_TYPE = "(new type: the glue fields)"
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


# -- drawing -------------------------------------------------------------------------------


def draft_image(draft: BoardDraft, bad: set[Cell], max_pixels: int = 2048) -> np.ndarray:
    """The draft's cells as an RGB image (row 0 north): walls, floor, target, problem cells."""
    w, h = draft.width, draft.height
    ppc = int(max(2, min(48, max_pixels // max(w, h))))
    cells = np.empty((h, w, 3), np.uint8)
    cells[:] = FLOOR
    for x, y in draft.target:
        if draft.inside(x, y):
            cells[y, x] = TARGET_FILL
    walls = np.array([[ch == "#" for ch in row] for row in draft.rows], dtype=bool)
    cells[walls] = WALL
    for x, y in bad:
        if draft.inside(x, y):
            cells[y, x] = PROBLEM
    img = np.repeat(np.repeat(cells, ppc, axis=0), ppc, axis=1)
    if ppc >= 8:  # a grid, so cells can be aimed at
        img[::ppc, :] = (img[::ppc, :] * 0.85).astype(np.uint8)
        img[:, ::ppc] = (img[:, ::ppc] * 0.85).astype(np.uint8)
    return img


class DraftScene:
    """Draws a draft into one client's scene (redrawn after each edit)."""

    def __init__(self, client: viser.ClientHandle, prefix: str = "/editor"):
        self.client = client
        self.prefix = prefix
        self.handles: list[Any] = []

    def draw(self, draft: BoardDraft, bad: set[Cell]) -> None:
        """Draw the draft afresh, the cells in ``bad`` marked as problems."""
        scene, p = self.client.scene, self.prefix
        w, h = draft.width, draft.height
        layer = max(0.03, 0.004 * max(w, h))
        self.clear()
        img = np.flipud(draft_image(draft, bad)).copy()
        self.handles.append(scene.add_image(f"{p}/floor", img, float(w), float(h), position=(w / 2, -h / 2, 0.0),
                                            format="png", cast_shadow=False, receive_shadow=False))
        target = {(int(c[0]), int(c[1])) for c in draft.target}
        segs = []
        for x, y in target:
            wx, wy = float(x), -float(y)
            for (nx, ny), seg in (((x, y - 1), [[wx, wy], [wx + 1, wy]]), ((x, y + 1), [[wx, wy - 1], [wx + 1, wy - 1]]),
                                  ((x - 1, y), [[wx, wy], [wx, wy - 1]]), ((x + 1, y), [[wx + 1, wy], [wx + 1, wy - 1]])):
                if (nx, ny) not in target:
                    segs.append([[*seg[0], layer], [*seg[1], layer]])
        if segs:
            self.handles.append(scene.add_line_segments(f"{p}/target", np.array(segs, np.float32), TARGET_LINE,
                                                        thickness=0.09))
        tiles = draft.tiles
        if not tiles:
            return
        n = len(tiles)
        kinds = draft.kinds()
        kind_colors = {k: palette_color(TILE_PALETTE, i) for i, k in enumerate(kinds)}
        labels = sorted({g for t in tiles for g in t["glues"] if g is not None})
        glue_colors = {g: palette_color(GLUE_PALETTE, i) for i, g in enumerate(labels)}
        world = np.array([[t["x"] + 0.5, -(t["y"] + 0.5), 0.0] for t in tiles], np.float32)
        ident = np.tile(np.array([1.0, 0.0, 0.0, 0.0], np.float32), (n, 1))
        v, f = box_mesh(TILE_SIZE, TILE_SIZE, 3 * layer)
        colors = albedo([kind_colors[tuple(t["glues"])] for t in tiles])
        self.handles.append(scene.add_batched_meshes_simple(f"{p}/tiles", v, f, ident, world, batched_colors=colors,
                                                            cast_shadow=False, receive_shadow=False, lod="off"))
        ev, ef = box_mesh(EDGE_SIZE, EDGE_SIZE, 2 * layer)
        self.handles.append(scene.add_batched_meshes_simple(f"{p}/tile_edges", ev, ef, ident, world,
                                                            batched_colors=albedo(EDGE)[0], cast_shadow=False,
                                                            receive_shadow=False, lod="off"))
        marks = [(i, e) for i, t in enumerate(tiles) for e in range(4) if t["glues"][e] is not None]
        if marks:
            ub, uf = box_mesh(1.0, 1.0, 1.0, -0.5)
            pos = np.array([[world[i, 0] + _MARK_OFFSET[e][0], world[i, 1] + _MARK_OFFSET[e][1], 4 * layer]
                            for i, e in marks], np.float32)
            self.handles.append(scene.add_batched_meshes_simple(
                f"{p}/glues", ub, uf, ident[:1].repeat(len(marks), 0), pos,
                batched_scales=np.array([_MARK_SCALE[e] for _, e in marks], np.float32),
                batched_colors=albedo([glue_colors[tiles[i]["glues"][e]] for i, e in marks]),
                cast_shadow=False, receive_shadow=False, lod="off"))
        seed = next((i for i, t in enumerate(tiles) if t.get("fixed")), None)
        if seed is not None:
            dv, df = disk_mesh(0.17, 6 * layer)
            self.handles.append(scene.add_mesh_simple(f"{p}/seed", dv, df, color=tuple(int(c) for c in albedo(SEED)[0]),
                                                      position=tuple(float(c) for c in world[seed]),
                                                      cast_shadow=False, receive_shadow=False))

    def clear(self) -> None:
        """Take the draft off the scene."""
        for handle in self.handles:
            try:
                handle.remove()
            except Exception:  # gone with the client already
                pass
        self.handles.clear()


def cell_of_ray(origin: tuple, direction: tuple) -> Cell | None:
    """The board cell a pointer ray meets on the floor (z = 0), if it points down."""
    ox, oy, oz = (float(c) for c in origin)
    dx, dy, dz = (float(c) for c in direction)
    if dz >= 0:
        return None
    t = -oz / dz
    return int(math.floor(ox + t * dx)), int(math.floor(-(oy + t * dy)))


def cells_of_rect(camera: Any, lo: tuple, hi: tuple) -> list[Cell]:
    """The cells under a screen rectangle (corners 0..1) for the top-down camera the viewer uses."""
    px, py, pz = (float(c) for c in camera.position)
    wpp = 2 * pz * math.tan(float(camera.fov) / 2) / float(camera.image_height)
    iw, ih = float(camera.image_width), float(camera.image_height)

    def world(u: float, v: float) -> tuple[float, float]:
        return px + (u - 0.5) * iw * wpp, py - (v - 0.5) * ih * wpp

    (x0, y0), (x1, y1) = world(*lo), world(*hi)
    cx0, cx1 = sorted((math.floor(x0), math.floor(x1)))
    cy0, cy1 = sorted((math.floor(-y0), math.floor(-y1)))
    return [(x, y) for y in range(cy0, cy1 + 1) for x in range(cx0, cx1 + 1)]


# -- the panel ----------------------------------------------------------------------------------


class EditorPanel:
    """The "Edit board" folder of one tab."""

    def __init__(self, session: "Session", order: float):
        self.s = session
        gui = session.client.gui
        self.gui = gui
        self.draft: BoardDraft | None = None
        self.origin: str | None = None
        self.active = False
        self.scene = DraftScene(session.client)
        self.saved: str | None = None
        self.may_save = True  # False for a browser whose token may only read
        self.folder = gui.add_folder("Edit board", order=order, expand_by_default=False)
        with self.folder:
            self.edit_button = gui.add_button("Edit board", icon=viser.Icon.PENCIL,
                                              hint="edit a copy of this board; saving makes a new board")
            self.tool = gui.add_dropdown("Tool", TOOLS, initial_value="Wall", visible=False,
                                         hint="click a cell; shift-drag a rectangle to apply to all its cells")
            self.palette = gui.add_dropdown("Tile type", (NEW_TYPE,), visible=False)
            self.glue_fields = [gui.add_text(f"Glue {d}", "", visible=False) for d in "NESW"]
            self.retype_button = gui.add_button("Change this type", visible=False,
                                                hint="give every tile of the chosen type the glues above")
            self.rules = gui.add_text("Glue rules", "", visible=False, hint="pairs that stick, e.g. A-B, C-D")
            self.reflexive = gui.add_checkbox("Equal labels stick", False, visible=False)
            self.rules_button = gui.add_button("Apply glue rules", visible=False)
            self.history = gui.add_button_group("Edits", ("Undo edit", "Redo edit"), visible=False)
            self.name = gui.add_text("Name", "", visible=False)
            self.problems_html = gui.add_html("")
            self.save_button = gui.add_button("Save as new board", icon=viser.Icon.DEVICE_FLOPPY, visible=False)
            self.leave_button = gui.add_button("Leave editor", visible=False)
        self.edit_button.on_click(lambda e: self.start())
        self.palette.on_update(self._on_palette)
        self.rules_button.on_click(lambda e: self.apply_rules())
        self.retype_button.on_click(lambda e: self.retype())
        self.history.on_click(lambda e: self.undo() if e.target.value == "Undo edit" else self.redo())
        self.save_button.on_click(lambda e: self.save())
        self.leave_button.on_click(lambda e: self.stop())
        self._controls = [self.tool, self.palette, *self.glue_fields, self.retype_button, self.rules, self.reflexive, self.rules_button,
                          self.history, self.name, self.save_button, self.leave_button]

    # -- entering and leaving ------------------------------------------------------------
    def start(self) -> bool:
        """Edit a copy of the board this tab shows."""
        s = self.s
        if s.instance is None:
            self.problems_html.content = "<i>Open a board first, or make a blank one under New board.</i>"
            return False
        # The board as stored (tiles at its start), so the new board differs from it by the edits alone.
        self._begin(BoardDraft.of(s.instance), s.board_id)
        return True

    def start_blank(self, width: int, height: int) -> None:
        """Edit a new, empty board."""
        try:
            draft = BoardDraft.blank(width, height)
        except ValueError as e:
            self.problems_html.content = f"<span style='color:#b00020'>{html.escape(str(e))}</span>"
            return
        self.folder.expand_by_default = True
        self._begin(draft, None)

    def _begin(self, draft: BoardDraft, origin: str | None) -> None:
        s = self.s
        s.workbench.compare.stop(reload=False)
        s.leave_board_view()
        self.draft, self.origin, self.active, self.saved = draft, origin, True, None
        self.name.value = str(draft.doc.get("name") or "") + (" (edited)" if origin else "")
        self.rules.value = draft.rules_text()
        self.reflexive.value = bool(draft.doc["glue_rules"].get("reflexive"))
        for c in self._controls:
            c.visible = True
        self.edit_button.visible = False
        s.client.scene.on_click()(self._on_click)
        s.client.scene.on_rect_select(modifier="shift")(self._on_rect)
        fit_camera(s.client, draft.width, draft.height)
        self._refresh_palette()
        self.redraw()

    def stop(self, reload: bool = True) -> None:
        """Leave the editor without saving; the board comes back (``reload``)."""
        was = self.active
        self.active = False
        self.scene.clear()
        if was:
            scene = self.s.client.scene
            try:
                scene.remove_click_callback(self._on_click)
                scene.remove_rect_select_callback(self._on_rect)
            except Exception:  # already gone
                pass
        for c in self._controls:
            c.visible = False
        self.edit_button.visible = True
        if not was:
            return
        self.problems_html.content = ""
        if reload and self.s.board_id is not None:
            self.s.open_board(self.s.board_id)

    # -- the tools -------------------------------------------------------------------------
    def glues(self) -> Glues:
        """The glues of the glue fields, N E S W (empty: none)."""
        return tuple((str(f.value).strip() or None) for f in self.glue_fields)  # type: ignore[return-value]

    def _on_palette(self, event: Any) -> None:
        value = str(event.target.value)
        if value == NEW_TYPE or self.draft is None:
            return
        kind = next((k for k in self.draft.kinds() if type_name(k) == value), None)
        if kind is not None:
            for f, g in zip(self.glue_fields, kind):
                f.value = g or ""

    def _refresh_palette(self) -> None:
        if self.draft is None:
            return
        names = tuple(type_name(k) for k in self.draft.kinds())
        current = str(self.palette.value)
        self.palette.options = (NEW_TYPE, *names)
        self.palette.value = current if current in names else NEW_TYPE

    def click(self, cell: Cell, tool: str | None = None) -> bool:
        """Apply the tool (the chosen one by default) to one cell."""
        return self.apply([cell], tool)

    def apply(self, cells: list[Cell], tool: str | None = None) -> bool:
        """Apply the tool (the chosen one by default) to cells, as one edit; then redraw."""
        if not self.active or self.draft is None:
            return False
        changed = self.draft.apply(tool or str(self.tool.value), cells, self.glues())
        if changed:
            self._refresh_palette()
            self.redraw()
        return changed

    def _on_click(self, event: Any) -> None:
        cell = cell_of_ray(event.ray_origin, event.ray_direction)
        if cell is not None:
            self.click(cell)

    def _on_rect(self, event: Any) -> None:
        cells = cells_of_rect(self.s.client.camera, event.screen_min, event.screen_max)
        tool = str(self.tool.value)
        if tool in ("Tile", "Remove tile", "Set glues"):  # a rectangle of tiles: only on open cells
            cells = [c for c in cells if self.draft is not None and not self.draft.is_wall(*c)]
        self.apply(cells[:10_000])

    def retype(self) -> bool:
        """Give every tile of the type chosen in *Tile type* the glues of the glue fields."""
        if self.draft is None:
            return False
        old = next((k for k in self.draft.kinds() if type_name(k) == str(self.palette.value)), None)
        if old is None or not self.draft.retype(old, self.glues()):
            return False
        self._refresh_palette()
        self.palette.value = type_name(self.glues())  # the type now goes by its new glues
        self.redraw()
        return True

    def apply_rules(self) -> bool:
        """Set the glue rules from the *Glue rules* field and the reflexive box (one edit)."""
        if self.draft is None:
            return False
        try:
            pairs = parse_rules(str(self.rules.value))
        except ValueError as e:
            self.problems_html.content = f"<span style='color:#b00020'>{html.escape(str(e))}</span>"
            return False
        changed = self.draft.set_rules(pairs, bool(self.reflexive.value))
        self.redraw()
        return changed

    def undo(self) -> None:
        """Take back the last edit."""
        if self.draft is not None and self.draft.undo():
            self._after_history()

    def redo(self) -> None:
        """Make again the last edit taken back."""
        if self.draft is not None and self.draft.redo():
            self._after_history()

    def _after_history(self) -> None:
        assert self.draft is not None
        self.rules.value = self.draft.rules_text()
        self.reflexive.value = bool(self.draft.doc["glue_rules"].get("reflexive"))
        self._refresh_palette()
        self.redraw()

    # -- showing and saving -------------------------------------------------------------------
    def problems(self) -> list[str]:
        """What keeps the draft from being saved, in words."""
        return [text for text, _ in self.draft.problems()] if self.draft is not None else []

    def redraw(self) -> None:
        """Draw the draft, list its problems, and allow saving only without any."""
        draft = self.draft
        if draft is None:
            return
        problems = draft.problems()
        bad = {c for text, cells in problems if "connected" not in text for c in cells}
        self.scene.draw(draft, bad)
        self.save_button.disabled = bool(problems) or not self.may_save
        n = len(draft.tiles)
        head = (f"<b>Editing</b> {'a copy of board ' + html.escape(self.origin) if self.origin else 'a new board'}: "
                f"{draft.width}×{draft.height}, {n} tile{'s' * (n != 1)}, {len(draft.target)} target cells")
        if problems:
            items = "".join(f"<li>{html.escape(t)}</li>" for t, _ in problems)
            body = f"<div style='color:#b00020'>Cannot save yet:<ul style='margin:0;padding-left:1.2em'>{items}</ul></div>"
        else:
            body = "<div style='color:#1b7f3a'>Ready to save.</div>"
        self.problems_html.content = f"<div style='font-size:0.85em'>{head}{body}</div>"

    def save(self) -> str | None:
        """Store the draft as a new board (made in the editor, from its origin) and open it; its id."""
        draft = self.draft
        if draft is None:
            return None
        if draft.problems():
            self.redraw()
            return None
        draft.set_name(str(self.name.value).strip() or str(draft.doc.get("name") or "edited board"))
        try:
            inst = draft.instance()
            board_id = self.s.api.create_board(inst, origin=self.origin, editor=True)
        except formats.FormatError as e:
            self.problems_html.content = f"<span style='color:#b00020'>{html.escape(str(e))}</span>"
            return None
        except ServiceError as e:
            self.problems_html.content = f"<span style='color:#b00020'>{html.escape(str(e))}</span>"
            return None
        self.saved = board_id
        self.stop(reload=False)
        self.s.open_board(board_id)
        self.s.client.add_notification("Board saved", f"Board {board_id} made in the editor"
                                       + (f" from board {self.origin}." if self.origin else "."),
                                       color="green", auto_close_seconds=6.0)
        return board_id
