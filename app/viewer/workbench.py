"""The viewer's workbench: the panels of one tab beside its board, and two of them, new boards and exports.

:class:`Workbench` creates a tab's panels and wires them to each other, so no
panel knows another: "New board" (generator parameters, the paper's presets,
blank boards, examples), "Export" (pictures and animations), "Compare plans"
(:mod:`app.viewer.compare`) and "Edit board" (:mod:`app.viewer.editor`). Each
panel is a folder of the tab's GUI and acts through the tab's
:class:`~app.viewer.host.PanelHost` and its API client: boards are made
through ``POST /api/boards``, pictures and animations come from the export
routes, plans from the jobs' solutions.
"""

from __future__ import annotations

import html
import json
import logging
import random
from importlib import resources
from typing import TYPE_CHECKING, Any, Callable

import viser

from tiltcore import formats, render
from tiltcore.generate import INSTANCE_SETS

from .api import ServiceError
from .compare import COMPARE_GAP, ComparePanel
from .editor import EditorPanel
from .markup import error_html, note_html

if TYPE_CHECKING:
    from .host import PanelHost

__all__ = ["Workbench", "NewBoardPanel", "ExportPanel", "ComparePanel", "CUSTOM", "PRESETS", "BOARD_TYPES",
           "MAX_ROUTE_MOVES", "COMPARE_GAP", "example_documents", "set_grid_text"]

log = logging.getLogger("tilt.viewer")

#: Generator presets: the paper's two instance sets, and free choice.
CUSTOM = "custom"
PRESETS = {
    "InstanceSet1": "instanceset1",
    "InstanceSet2": "instanceset2",
}
BOARD_TYPES = ("cave", "maze")
#: Longest move string sent to the image route (longer: drawn here).
MAX_ROUTE_MOVES = 20_000


# -- example boards --------------------------------------------------------------------------


def example_documents() -> list[dict]:
    """The instance documents shipped in ``app/examples``, smallest board first."""
    folder = resources.files("app") / "examples"
    docs = [json.loads(f.read_text()) for f in folder.iterdir() if f.name.endswith(".json")]
    return sorted(docs, key=lambda d: (d["board"]["width"] * d["board"]["height"], d.get("name", "")))


def set_grid_text(key: str) -> str:
    """The parameter grid of one of the paper's instance sets, in words."""
    g = INSTANCE_SETS[key]

    def join(v: tuple) -> str:
        return "/".join(str(x) for x in v)

    return (f"boards {join(g['size'])}, targets {join(g['target'])}, extra tiles {join(g['extra'])}, "
            f"glue types {join(g['glues'])}; cave or maze, with or without a seed")


# -- new board -------------------------------------------------------------------------------


class NewBoardPanel:
    """The "New board" folder: generator parameters, the paper's presets, blank boards, examples."""

    def __init__(self, session: "PanelHost", order: float, expand: bool,
                 open_blank: Callable[[int, int], None] = lambda w, h: None):
        self.s = session
        self.open_blank = open_blank  # opens the editor on an empty board W x H
        gui = session.client.gui
        self.folder = gui.add_folder("New board", order=order, expand_by_default=expand)
        with self.folder:
            self.preset = gui.add_dropdown("Preset", (CUSTOM, *PRESETS), initial_value=CUSTOM,
                                           hint="an instance of the paper's sets, drawn at random")
            self.preset_html = gui.add_html("")
            self.board_type = gui.add_dropdown("Board type", BOARD_TYPES, initial_value="cave")
            self.size = gui.add_number("Size", 20, min=5, max=256, step=1)
            self.target_size = gui.add_number("Target size", 4, min=1, max=400, step=1)
            self.extra = gui.add_number("Extra tiles", 1, min=0, max=400, step=1)
            self.glues = gui.add_number("Glue types", 2, min=1, max=26, step=1)
            self.fixed = gui.add_checkbox("Fixed seed", False)
            self.seed = gui.add_number("Random seed", 1, min=0, max=2**31 - 1, step=1)
            self.create_button = gui.add_button("New board", icon=viser.Icon.PLUS,
                                                hint="generate a board with these parameters and open it")
            self.blank_w = gui.add_number("Blank width", 10, min=3, max=256, step=1)
            self.blank_h = gui.add_number("Blank height", 8, min=3, max=256, step=1)
            self.blank_button = gui.add_button("Blank board W×H", icon=viser.Icon.SQUARE,
                                               hint="an empty walled board, opened in the editor")
            self.examples_button = gui.add_button("Add example boards", icon=viser.Icon.DATABASE, visible=False,
                                                  hint="store the example instances shipped with tilt")
            self.status = gui.add_html("")
        self.preset.on_update(self._on_preset)
        self.create_button.on_click(lambda e: self.create())
        self.blank_button.on_click(lambda e: self.blank())
        self.examples_button.on_click(lambda e: self.add_examples())

    def offer_examples(self, show: bool) -> None:
        """Show "Add example boards" (on a service with no boards) or hide it."""
        self.examples_button.visible = show
        if show and not self.examples_button.disabled:
            self.status.content = note_html("<i>The service has no boards yet: make one, or add the examples.</i>")

    def _on_preset(self, event: Any) -> None:
        name = str(event.target.value)
        if name not in PRESETS:
            self.preset_html.content = ""
            return
        key = PRESETS[name]
        g = INSTANCE_SETS[key]
        rng = random.Random()
        self.board_type.value = rng.choice(BOARD_TYPES)
        self.size.value = rng.choice(g["size"])
        self.target_size.value = rng.choice(g["target"])
        self.extra.value = rng.choice(g["extra"])
        self.glues.value = rng.choice(g["glues"])
        self.fixed.value = rng.random() < 0.5
        self.seed.value = rng.randrange(1, 10_000)
        self.preset_html.content = note_html(f"<b>{name}</b>: {html.escape(set_grid_text(key))}. "
                                             "Choose again for another member.")

    def parameters(self) -> dict:
        """The generator parameters as the API takes them."""
        return {"board": str(self.board_type.value), "size": int(self.size.value),
                "target_size": int(self.target_size.value), "extra": int(self.extra.value),
                "glues": int(self.glues.value), "fixed": bool(self.fixed.value), "seed": int(self.seed.value)}

    def create(self) -> str | None:
        """Generate a board through the API and open it; its id."""
        params = self.parameters()
        self.status.content = note_html("<i>Generating…</i>")
        try:
            board_id = self.s.api.generate_board(params)
        except ServiceError as e:
            self.status.content = error_html(str(e))
            return None
        self.status.content = note_html(f"Board {html.escape(board_id)} made.")
        self.examples_button.visible = False
        self.s.open_board(board_id)
        return board_id

    def blank(self) -> None:
        """Open the editor on an empty board with a wall around it."""
        self.open_blank(int(self.blank_w.value), int(self.blank_h.value))

    def add_examples(self) -> list[str]:
        """Store the shipped examples through the API and open the first; their ids."""
        ids = []
        try:
            for doc in example_documents():
                ids.append(self.s.api.create_board(formats.from_data(doc)))
        except (ServiceError, formats.FormatError) as e:
            self.status.content = error_html(str(e))
            return ids
        self.examples_button.visible = False
        self.status.content = note_html(f"{len(ids)} example boards added (ids {html.escape(', '.join(ids))}).")
        if ids:
            self.s.open_board(ids[0])
        return ids


# -- exports ---------------------------------------------------------------------------------


class ExportPanel:
    """The "Export" folder: the board as shown (PNG, SVG) or the plan (GIF, MP4), downloaded."""

    def __init__(self, session: "PanelHost", order: float):
        self.s = session
        gui = session.client.gui
        with gui.add_folder("Export", order=order, expand_by_default=False):
            self.buttons = gui.add_html(note_html("PNG and SVG: the board as shown. GIF and MP4: the plan being played "
                                                  "(or your own steps when there is no plan)."))
            self.png = gui.add_button("Export PNG", icon=viser.Icon.PHOTO)
            self.svg = gui.add_button("Export SVG", icon=viser.Icon.VECTOR)
            self.gif = gui.add_button("Export GIF", icon=viser.Icon.GIF)
            self.mp4 = gui.add_button("Export MP4", icon=viser.Icon.MOVIE)
            self.status = gui.add_html("")
        for fmt in ("png", "svg", "gif", "mp4"):
            getattr(self, fmt).on_click(lambda e, fmt=fmt: self.export(fmt))
        self.last: tuple[str, int] | None = None  # the last file sent: name and size

    def export(self, fmt: str) -> str | None:
        """Draw and send one file to the browser; its name."""
        s = self.s
        if s.instance is None:
            self.status.content = error_html("no board is open")
            return None
        self.status.content = note_html(f"<i>Drawing {fmt.upper()}…</i>")
        try:
            name, data = self._picture(fmt) if fmt in ("png", "svg") else self._animation(fmt)
        except (ServiceError, render.RenderError) as e:
            self.status.content = error_html(str(e))
            return None
        if data is None:
            return None
        s.client.send_file_download(name, data, save_immediately=True)
        self.last = (name, len(data))
        self.status.content = note_html(f"Sent {html.escape(name)} ({len(data) / 1024:.0f} kB).")
        return name

    def _picture(self, fmt: str) -> tuple[str, bytes]:
        s = self.s
        with s.lock:
            xy = s.configuration()
            path = s.shown_path()
            inst, board_id, moved_start = s.instance, s.board_id, bool(s.start)
        label = f"board-{board_id}" + (f"-after-{len(path)}-steps" if path else "")
        if board_id is not None and not moved_start and len(path) <= MAX_ROUTE_MOVES:
            return f"{label}.{fmt}", s.api.image(board_id, fmt, path or None)
        # A job's own start positions (or a very long path): drawn here, by the same renderer.
        return f"{label}.{fmt}", render.board_image(inst.with_positions(list(xy)), fmt)

    def _animation(self, fmt: str) -> tuple[str, bytes | None]:
        s = self.s
        with s.lock:
            plan, hand, inst = s.plan, s.hand, s.instance
        if plan is not None and plan.job_id is not None:
            return f"job-{plan.job_id}.{fmt}", s.api.animation(plan.job_id, fmt)
        path = hand.current.path if hand is not None else ""
        if not path:
            self.status.content = error_html("nothing to animate: open or solve a job, or make some steps by hand")
            return "", None
        # The hand's path counts from the instance's positions (a job's start included).
        return f"board-{s.board_id}-steps.{fmt}", render.animation_bytes(inst, path, fmt)


class Workbench:
    """The workbench panels of one tab, wired to each other here (a panel never imports another)."""

    def __init__(self, session: "PanelHost", front_page: bool):
        self.new_board = NewBoardPanel(session, order=0.3 if front_page else 6, expand=front_page,
                                       open_blank=lambda w, h: self.editor.start_blank(w, h))
        self.export = ExportPanel(session, order=4.5)
        self.compare = ComparePanel(session, order=3.5)
        self.editor = EditorPanel(session, order=5.5, before_edit=lambda: self.compare.stop(reload=False))

    def read_only(self) -> None:
        """A browser whose token may not create boards: the buttons that would are off, and say why."""
        nb, ed = self.new_board, self.editor
        for b in (nb.create_button, nb.examples_button, ed.save_button):
            b.disabled = True
        ed.may_save = False
        nb.status.content = note_html("<i>Making boards needs a token with role write; this one may look, play "
                                      "and tilt.</i>")

    def board_closing(self) -> None:
        """Another board is about to be shown: end the comparison and the editing."""
        self.compare.stop(reload=False)
        self.editor.stop(reload=False)
