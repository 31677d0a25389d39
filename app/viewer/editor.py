"""The "Edit board" folder of one tab: the editor's tools, its palette, glue rules and saving.

:class:`EditorPanel` edits a :class:`~app.viewer.draft.BoardDraft` (the
state, tested alone) drawn by :class:`~app.viewer.draft_scene.DraftScene`:
clicks on the scene apply the chosen tool to the cell under the pointer, a
shift-drag applies it to every cell of the rectangle, and "Save as new board"
stores the draft through the API as a new board made in the editor (the
board it came from named as its origin), so jobs of the old board stay valid.
The panel knows its tab only through :class:`~app.viewer.host.PanelHost`.
The draft's and the drawing's names are importable from here as before.
"""

from __future__ import annotations

import html
from typing import TYPE_CHECKING, Any, Callable

import viser

from tiltcore import formats

from .api import ServiceError
from .draft import MAX_UNDO, TOOLS, BoardDraft, Cell, Glues, parse_rules, type_name
from .draft_scene import PROBLEM, DraftScene, cell_of_ray, cells_of_rect, draft_image
from .scene import fit_camera

if TYPE_CHECKING:
    from .host import PanelHost

__all__ = ["EditorPanel", "NEW_TYPE", "BoardDraft", "Cell", "Glues", "MAX_UNDO", "TOOLS", "parse_rules", "type_name",
           "PROBLEM", "DraftScene", "cell_of_ray", "cells_of_rect", "draft_image"]

NEW_TYPE = "(new type: the glue fields)"


class EditorPanel:
    """The "Edit board" folder of one tab."""

    def __init__(self, session: "PanelHost", order: float, before_edit: Callable[[], None] = lambda: None):
        self.s = session
        self.before_edit = before_edit  # ends whatever else draws on the scene (the comparison)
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
        self.before_edit()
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
