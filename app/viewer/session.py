"""One browser tab of the viewer: its GUI, the board it shows, and how it opens boards and jobs.

Each tab gets its own :class:`Session` in viser's ``on_client_connect``, so
tabs never share state. The session is put together from parts of one
concern each, every part a class on top of the tab's state
(:mod:`app.viewer.state`):

* :mod:`app.viewer.motion`: the queue of motion and the worker thread drawing it;
* :mod:`app.viewer.playback`: playing a plan, its step buttons and timeline;
* :mod:`app.viewer.hand`: tilting by hand, undo, redo, reset, typed scripts;
* :mod:`app.viewer.solving`: submitting a job, following it, loading its plan.

This module lays out the GUI, loads boards and jobs, and creates the
workbench panels (:mod:`app.viewer.workbench`), which know the session only
through :class:`~app.viewer.host.PanelHost`.
"""

from __future__ import annotations

import html
from typing import Any

import viser

from .api import ServiceError, job_board_id
from .hand import HAND_STEP_S, TILT_TOTAL_S, HandTilting
from .motion import FPS
from .playback import MOVE_WINDOW
from .scene import AMBIENT, BoardScene
from .solving import Solving
from .tracks import HandTrack
from .workbench import Workbench

__all__ = ["Session", "ARROWS", "COLOR_MODES", "FPS", "HAND_STEP_S", "MOVE_WINDOW", "TILT_TOTAL_S"]

ARROWS = {"arrowup": "N", "arrowright": "E", "arrowdown": "S", "arrowleft": "W"}
COLOR_MODES = ("glue type", "polyomino")


class Session(HandTilting, Solving):
    """The viewer for one connected client (browser tab)."""

    # -- life cycle ------------------------------------------------------------------
    def open(self, page: tuple[str, str] | None) -> None:
        """Build the scene and GUI, then load the board or job the page names."""
        self.page = page
        scene = self.client.scene
        scene.configure_environment_map(hdri=None)  # the default HDRI costs seconds per load in software WebGL
        scene.configure_default_lights(enabled=False, cast_shadow=False)
        scene.add_light_ambient("/light/ambient", intensity=AMBIENT)  # flat colours, see scene.albedo
        self._build_gui(first="plan" if page and page[0] == "job" else "hand", chooser=page is None)
        self._start_motion()
        try:
            if page is None:
                self._set_header("<b>tilt viewer</b>: pick a board below, or open a board's or job's viewer link.")
                self._list_boards()
            elif page[0] == "board":
                self.load_board(page[1])
            else:
                self.open_job(page[1])
        except ServiceError as e:
            self._fail(str(e))
        finally:
            self.ready.set()

    def close(self) -> None:
        """Stop the worker and any job watch (the tab went away)."""
        with self.cond:
            self.closed = True
            self.playing = False
            self.cond.notify_all()

    def _fail(self, message: str) -> None:
        self.error = message
        self._set_header(f"<b style='color:#b00020'>Cannot open:</b> {html.escape(message)}")
        self.client.add_notification("Cannot open", message, color="red", with_close_button=True)

    # -- GUI -----------------------------------------------------------------------------
    def _build_gui(self, first: str, chooser: bool = False) -> None:
        gui = self.client.gui
        self.header = gui.add_html("<b>tilt viewer</b>", order=0)
        order_plan, order_hand = (1, 2) if first == "plan" else (2, 1)

        with gui.add_folder("Plan", order=order_plan, expand_by_default=True):
            self._build_job_status()
            self._build_plan_controls()

        with gui.add_folder("Tilt by hand", order=order_hand, expand_by_default=True):
            self._build_hand_controls()

        with gui.add_folder("Solve from here", order=3, expand_by_default=False):
            self._build_solve_controls()

        with gui.add_folder("View", order=4, expand_by_default=True):
            self.color_dropdown = gui.add_dropdown("Colour tiles by", COLOR_MODES, initial_value=COLOR_MODES[0])
            self.fit_button = gui.add_button("Fit board to view", icon=viser.Icon.FOCUS_CENTERED)
            self.legend = gui.add_html("")

        self.workbench = Workbench(self, front_page=chooser)

        self.open_folder = gui.add_folder("Open another board", order=0.5 if chooser else 5, expand_by_default=chooser)
        with self.open_folder:
            self.board_dropdown = gui.add_dropdown("Board", ("(refresh the list)",))
            self.open_group = gui.add_button_group("Boards", ("Refresh", "Open"))
            self.job_text = gui.add_text("Job id", "")
            self.open_job_button = gui.add_button("Open job")

        self.color_dropdown.on_update(self._on_color)
        self.fit_button.on_click(lambda e: self.scene and self.scene.fit_camera())
        self.open_group.on_click(self._on_open_group)
        self.open_job_button.on_click(lambda e: self._open_job_text())

        for key, d in ARROWS.items():
            cmd = gui.add_command(f"Tilt {d}", hotkey=key, description=f"step (or full tilt) {d}")
            cmd.on_trigger(lambda e, d=d: self.tilt(d))
        gui.add_command("Undo move", hotkey="Z").on_trigger(lambda e: self.undo())
        gui.add_command("Redo move", hotkey="Y").on_trigger(lambda e: self.redo())
        gui.add_command("Play or pause the plan", hotkey="P").on_trigger(lambda e: self.toggle_play())

    def _set_header(self, text: str) -> None:
        self.header.content = f"<div style='font-size:0.9em'>{text}</div>"

    # -- loading ------------------------------------------------------------------------
    def load_board(self, board_id: str, start: list | None = None) -> None:
        """Fetch a board and show it at its initial configuration (or at ``start``).

        A job solved from given start positions opens at those positions, so
        its plan, Reset and the steps so far all count from there.
        """
        instance, record = self.api.board(board_id)
        if start:
            instance = instance.with_positions([tuple(c) for c in start])
        self.workbench.board_closing()
        with self.cond:
            self.start = list(start) if start else None
            self.job_id = None
            self.plan = None
            self.playing = False
            self.board_id = str(board_id)
            self.record = record
            self.instance = instance
            if self.scene is not None:
                self.scene.remove()
            self.scene = BoardScene(self.client, instance)
            self.moves_text.disabled = False
            self.scene.set_color_by(self.color_dropdown.value)
            self.hand = HandTrack(instance)
            self.active = "hand"
            self._queue.clear()
            self._abort = True
            self._was_assembled = self.hand.current.frame.assembled
            self.scene.show(self.hand.current.frame)
            self._shown = self.hand.current.frame
            self.scene.fit_camera()
            self.legend.content = self.scene.legend_html()
            self._set_header(self._board_header(record))
            self._refresh_hand()
            self._refresh_plan()
            self.error = None

    def _board_header(self, record: dict) -> str:
        inst = self.instance
        assert inst is not None
        name = inst.name or record.get("name")
        title = f"Board {html.escape(str(self.board_id))}" + (f" · {html.escape(str(name))}" if name else "")
        seed = "fixed seed" if inst.has_seed else "no seed"
        extra = inst.extra_tiles
        return (f"<b>{title}</b><br>{inst.board.width}×{inst.board.height}, {len(inst.tiles)} tiles "
                f"(target {len(inst.target)}{f' + {extra} extra' if extra > 0 else ''}), {seed}")

    # -- view and open -------------------------------------------------------------------------
    def _on_color(self, event: Any) -> None:
        with self.cond:
            if self.scene is not None:
                self.scene.set_color_by(str(event.target.value))
                if self._shown is not None:
                    self.scene.show(self._shown)
                self.legend.content = self.scene.legend_html()

    def _list_boards(self) -> None:
        """Fill the board dropdown from the service's list."""
        try:
            boards = self.api.boards()
        except ServiceError as e:
            self.client.add_notification("Cannot list boards", str(e), color="red", auto_close_seconds=8.0)
            return
        labels = []
        self._board_ids = {}
        for b in reversed(boards):  # newest first
            bid = b.get("id")
            if bid is None:
                continue
            size = f" {b['width']}×{b['height']}" if "width" in b and "height" in b else ""
            label = f"{bid}: {b.get('name') or 'board'}{size}"
            self._board_ids[label] = str(bid)
            labels.append(label)
        self.board_dropdown.options = tuple(labels) or ("(no boards)",)
        self.workbench.new_board.offer_examples(not labels)

    def _on_open_group(self, event: Any) -> None:
        if event.target.value == "Refresh":
            self._list_boards()
            return
        bid = self._board_ids.get(str(self.board_dropdown.value))
        if bid is None:
            return
        try:
            self.load_board(bid)
        except ServiceError as e:
            self._fail(str(e))

    def open_job(self, job_id: str) -> None:
        """Show a job's board at the job's start, its live status, then its plan."""
        job = self.api.job(job_id)
        self.load_board(job_board_id(job), job.get("tiles"))
        self._show_job(str(job_id), job)
        self.watch_job(job_id, self.instance, "")

    def _open_job_text(self) -> None:
        job_id = str(self.job_text.value).strip()
        if not job_id:
            return
        try:
            self.open_job(job_id)
        except ServiceError as e:
            self._fail(str(e))

    def open_board(self, board_id: str) -> None:
        """Show another board in this tab (a new one, an example, a saved edit)."""
        try:
            self.load_board(str(board_id))
        except ServiceError as e:
            self._fail(str(e))
            return
        self._list_boards()

    def leave_board_view(self) -> None:
        """Take the board off the scene while a panel draws its own (comparing, editing)."""
        with self.cond:
            self.playing = False
            self._refresh_play_button()
            self._queue.clear()
            self._abort = True
            if self.scene is not None:
                self.scene.remove()
                self.scene = None
            # Button groups cannot be disabled in viser: tilt, undo, redo and reset check for a scene instead.
            for control in (self.moves_text, self.play_button):
                control.disabled = True  # until a board is shown again

    def shown_path(self) -> str:
        """Steps from the board's initial configuration (or the job's start) to what the board shows."""
        with self.lock:
            if self.active == "plan" and self.plan is not None:
                return self.plan.path
            return self.hand.current.path if self.hand is not None else ""

    # -- state for callers ---------------------------------------------------------------
    def configuration(self) -> tuple:
        """The configuration the board shows (or will show once motion ends)."""
        with self.lock:
            if self.active == "plan" and self.plan is not None:
                return self.plan.frame.xy
            return self.hand.current.frame.xy if self.hand is not None else ()
