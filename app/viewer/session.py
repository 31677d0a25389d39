"""One browser tab of the viewer: its board, plan, hand history, GUI and motion.

Each tab gets its own :class:`Session` in viser's ``on_client_connect``, so
tabs never share state. GUI callbacks change the state at once (under the
session lock) and queue the motion; one worker thread per tab animates the
queue and plays plans, so a click is answered immediately and the drawing
catches up smoothly.
"""

from __future__ import annotations

import html
import logging
import threading
import time
import warnings
from collections import deque
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

from tiltcore.model import Instance
from tiltcore.sim import Frame, MoveError, verify

from .api import TERMINAL, ServiceError, job_board_id
from .scene import AMBIENT, BoardScene, bonds_of
from .tracks import HandTrack, PlanTrack, Transition

if TYPE_CHECKING:
    from . import Viewer

log = logging.getLogger("tilt.viewer")

# A tab can close while its worker draws the next frame; viser then warns that the
# update will never be delivered, which is exactly what should happen.
warnings.filterwarnings("ignore", message=r"Queued a \w+ on a closed connection", category=UserWarning)

FPS = 30.0
HAND_STEP_S = 0.2  # one step by hand
TILT_TOTAL_S = 1.2  # a full tilt never takes longer than this on screen
MOVE_WINDOW = 160  # characters of a long move string shown around the current move
ARROWS = {"arrowup": "N", "arrowright": "E", "arrowdown": "S", "arrowleft": "W"}
COLOR_MODES = ("glue type", "polyomino")


def _smooth(f: float) -> float:
    return f * f * (3 - 2 * f)


class Session:
    """The viewer for one connected client (browser tab)."""

    def __init__(self, viewer: "Viewer", client: viser.ClientHandle):
        self.viewer = viewer
        self.client = client
        self.api = viewer.api
        self.lock = threading.RLock()
        self.cond = threading.Condition(self.lock)
        self.closed = False
        self.ready = threading.Event()
        self.page: tuple[str, str] | None = None
        self.start: list | None = None  # a job's own start positions, when the board opened at them
        self.board_id: str | None = None
        self.instance: Instance | None = None
        self.scene: BoardScene | None = None
        self.hand: HandTrack | None = None
        self.plan: PlanTrack | None = None
        self.active = "hand"  # which track the board shows: "hand" or "plan"
        self.playing = False
        self.speed = 4.0  # steps per second during playback
        self.full_tilt = False
        self.job_id: str | None = None
        self.job: dict | None = None
        self.error: str | None = None
        self._queue: deque[tuple[Transition, float]] = deque()
        self._abort = False
        self._shown: Frame | None = None
        self._was_assembled = False
        self._board_ids: dict[str, str] = {}
        self._worker = threading.Thread(target=self._run, daemon=True, name=f"tilt-viewer-{client.client_id}")

    # -- life cycle ------------------------------------------------------------------
    def open(self, page: tuple[str, str] | None) -> None:
        """Build the scene and GUI, then load the board or job the page names."""
        self.page = page
        scene = self.client.scene
        scene.configure_environment_map(hdri=None)  # the default HDRI costs seconds per load in software WebGL
        scene.configure_default_lights(enabled=False, cast_shadow=False)
        scene.add_light_ambient("/light/ambient", intensity=AMBIENT)  # flat colours, see scene.albedo
        self._build_gui(first="plan" if page and page[0] == "job" else "hand", chooser=page is None)
        self._worker.start()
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
            self.job_html = gui.add_html("<i>No plan yet: open a job's link, or solve from here.</i>")
            self.job_progress = gui.add_progress_bar(0.0, visible=False)
            self.cancel_button = gui.add_button("Cancel job", visible=False, color="red")
            self.moves_html = gui.add_html("")
            self.play_button = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY, disabled=True)
            self.step_group = gui.add_button_group("Go to", ("Start", "Back", "Next", "End"))
            self.timeline = gui.add_slider("Step", 0, 1, 1, 0, disabled=True)
            self.speed_slider = gui.add_slider("Speed (steps/s)", 0.5, 20.0, 0.5, self.speed)
            self.plan_status = gui.add_html("")

        with gui.add_folder("Tilt by hand", order=order_hand, expand_by_default=True):
            self.tilt_group = gui.add_button_group("Tilt", ("N", "E", "S", "W"), hint="or the arrow keys")
            self.full_tilt_box = gui.add_checkbox("Full tilt", False, hint="repeat the step until nothing moves")
            self.history_group = gui.add_button_group("History", ("Undo", "Redo", "Reset"))
            self.moves_text = gui.add_text("Steps so far", "", hint="copy them, or type a script to replay it: "
                                           "NNE, (NESW)x5 repeats, N* tilts fully")
            self.hand_status = gui.add_html("")

        with gui.add_folder("Solve from here", order=3, expand_by_default=False):
            try:
                names, default = self.api.planners()
            except ServiceError:
                names, default = [], None
            names = names or ["auto"]
            default = default if default in names else names[0]
            self.planner_dropdown = gui.add_dropdown("Planner", tuple(names), initial_value=default)
            self.timeout_number = gui.add_number("Time limit (s)", 30.0, min=1.0, max=3600.0, step=1.0)
            self.solve_button = gui.add_button("Solve from here", icon=viser.Icon.ROUTE)
            self.solve_status = gui.add_html("<div style='font-size:0.85em'><i>Submits a job for the configuration shown; "
                                             "its plan then plays from there.</i></div>")

        with gui.add_folder("View", order=4, expand_by_default=True):
            self.color_dropdown = gui.add_dropdown("Colour tiles by", COLOR_MODES, initial_value=COLOR_MODES[0])
            self.fit_button = gui.add_button("Fit board to view", icon=viser.Icon.FOCUS_CENTERED)
            self.legend = gui.add_html("")

        from .workbench import Workbench

        self.workbench = Workbench(self, front_page=chooser)

        self.open_folder = gui.add_folder("Open another board", order=0.5 if chooser else 5, expand_by_default=chooser)
        with self.open_folder:
            self.board_dropdown = gui.add_dropdown("Board", ("(refresh the list)",))
            self.open_group = gui.add_button_group("Boards", ("Refresh", "Open"))
            self.job_text = gui.add_text("Job id", "")
            self.open_job_button = gui.add_button("Open job")

        self.tilt_group.on_click(lambda e: self.tilt(e.target.value))
        self.history_group.on_click(lambda e: {"Undo": self.undo, "Redo": self.redo, "Reset": self.reset}[e.target.value]())
        self.full_tilt_box.on_update(lambda e: setattr(self, "full_tilt", bool(e.target.value)))
        self.moves_text.on_update(self._on_moves_text)
        self.play_button.on_click(lambda e: self.toggle_play())
        self.step_group.on_click(self._on_step_group)
        self.timeline.on_update(self._on_timeline)
        self.speed_slider.on_update(lambda e: setattr(self, "speed", float(e.target.value)))
        self.cancel_button.on_click(lambda e: self.cancel_job())
        self.solve_button.on_click(lambda e: self.solve_from_here())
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

    # -- tilting by hand -------------------------------------------------------------------
    def _take_hand(self) -> HandTrack:
        """Make the hand history current, starting from what the board shows."""
        assert self.hand is not None
        if self.active == "plan" and self.plan is not None:
            self.hand.rebase(self.plan.frame, self.plan.path)
            self.playing = False
            self._refresh_play_button()
        self.active = "hand"
        return self.hand

    def tilt(self, direction: str) -> bool:
        """A step (or full tilt) in ``direction`` by hand; False if nothing moved."""
        with self.cond:
            if self.hand is None or self.scene is None:  # no board shown (comparing or editing)
                return False
            hand = self._take_hand()
            tr = hand.move(direction, self.full_tilt)
            if tr is None:
                self.hand_status.content = self._hand_status_html(note=f"{direction}: nothing moves")
                return False
            k = len(tr.path) - 1
            self._enqueue(tr, HAND_STEP_S if k == 1 else min(0.09, TILT_TOTAL_S / k))
            self._refresh_hand()
            return True

    def undo(self) -> None:
        with self.cond:
            if self.hand is None or self.scene is None:
                return
            hand = self._take_hand()
            tr = hand.undo()
            if tr is not None:
                k = len(tr.path) - 1
                self._enqueue(tr, HAND_STEP_S if k == 1 else min(0.06, TILT_TOTAL_S / k))
            self._refresh_hand()

    def redo(self) -> None:
        with self.cond:
            if self.hand is None or self.scene is None:
                return
            hand = self._take_hand()
            tr = hand.redo()
            if tr is not None:
                k = len(tr.path) - 1
                self._enqueue(tr, HAND_STEP_S if k == 1 else min(0.06, TILT_TOTAL_S / k))
            self._refresh_hand()

    def reset(self) -> None:
        """Back to the board's initial configuration (the plan's playhead too)."""
        with self.cond:
            if self.hand is None or self.scene is None:
                return
            self.playing = False
            self.active = "hand"
            tr = self.hand.reset()
            if self.plan is not None and not self.plan.prefix:
                self.plan.go(0)
            self._enqueue(tr, 0.0, interrupt=True)
            self._refresh_hand()
            self._refresh_plan()

    def _on_moves_text(self, event: Any) -> None:
        if event.client is None:  # our own update
            return
        with self.cond:
            if self.hand is None:
                return
            text = str(event.target.value)
            if text == self.hand.current.path:
                return
            try:
                tr = self.hand.apply_path(text)
            except MoveError as e:  # a script that cannot be read names where and why
                self.hand_status.content = self._hand_status_html(note=str(e))
                return
            self.playing = False
            self.active = "hand"
            self._enqueue(tr, 0.0, interrupt=True)
            self._refresh_hand()

    def _hand_status_html(self, note: str = "") -> str:
        assert self.hand is not None
        entry = self.hand.current
        steps = len(entry.path)
        moves = self.hand.index
        text = f"{steps} step{'s' * (steps != 1)}"
        if moves:
            text += f" ({moves} move{'s' * (moves != 1)} here)"
        if entry.frame.assembled:
            text += " · <b style='color:#1b7f3a'>✔ assembled</b>"
        else:
            text += " · target not assembled"
        if note:
            text += f"<br><i>{html.escape(note)}</i>"
        return f"<div style='font-size:0.85em'>{text}</div>"

    def _refresh_hand(self) -> None:
        if self.hand is None:
            return
        self.moves_text.value = self.hand.current.path
        self.hand_status.content = self._hand_status_html()

    # -- playback --------------------------------------------------------------------------
    def _take_plan(self) -> PlanTrack | None:
        """Make the plan current; the board jumps back to its playhead if needed."""
        if self.plan is None:
            return None
        if self.active != "plan":
            self.active = "plan"
            self._enqueue(Transition((self._target_xy(), self.plan.frame.xy), self.plan.frame), 0.0, interrupt=True)
        return self.plan

    def _target_xy(self) -> tuple:
        """The configuration the board shows once queued motion ends."""
        if self._queue:
            return self._queue[-1][0].final.xy
        return self._shown.xy if self._shown is not None else ()

    def go(self, index: int, animate: bool = True) -> None:
        """Move the plan's playhead to ``index``."""
        with self.cond:
            plan = self._take_plan()
            if plan is None:
                return
            before = plan.index
            tr = plan.go(index)
            if tr is not None:
                single = abs(plan.index - before) == 1
                self._enqueue(tr, min(0.35, 1.0 / self.speed) if animate and single else 0.0, interrupt=not single)
            self._refresh_plan()

    def toggle_play(self) -> None:
        """Play the plan from the playhead (from the start if at the end), or pause."""
        with self.cond:
            if self.playing:
                self.playing = False
            else:
                plan = self._take_plan()
                if plan is None:
                    return
                if plan.index >= plan.last:
                    tr = plan.go(0)
                    if tr is not None:
                        self._enqueue(tr, 0.0, interrupt=True)
                self.playing = True
                self.cond.notify_all()
            self._refresh_play_button()
            self._refresh_plan()

    def _on_step_group(self, event: Any) -> None:
        with self.cond:
            if self.plan is None:
                return
            self.playing = False
            self._refresh_play_button()
            i = self.plan.index
            target = {"Start": 0, "Back": i - 1, "Next": i + 1, "End": self.plan.last}[event.target.value]
            self.go(target)

    def _on_timeline(self, event: Any) -> None:
        if event.client is None:
            return
        with self.cond:
            if self.plan is None:
                return
            self.playing = False
            self._refresh_play_button()
            self.go(int(event.target.value))

    def _refresh_play_button(self) -> None:
        if self.playing:
            self.play_button.label, self.play_button.icon = "Pause", viser.Icon.PLAYER_PAUSE
        else:
            self.play_button.label, self.play_button.icon = "Play", viser.Icon.PLAYER_PLAY

    def _refresh_plan(self) -> None:
        plan = self.plan
        has = plan is not None
        self.play_button.disabled = not has
        self.timeline.disabled = not has
        if plan is None:
            self.moves_html.content = ""
            self.plan_status.content = ""
            return
        if self.timeline.max != max(1, plan.last):
            self.timeline.max = max(1, plan.last)
        self.timeline.value = plan.index
        self.moves_html.content = self._moves_html(plan)
        frame = plan.frame
        text = f"Step {plan.index} of {plan.last}"
        if frame.assembled:
            text += " · <b style='color:#1b7f3a'>✔ target assembled</b>"
        elif plan.index == plan.last:
            text += " · <b style='color:#b00020'>target not assembled</b>"
        if self.active != "plan":
            text += " · <i>board shows your own moves; Play returns here</i>"
        self.plan_status.content = f"<div style='font-size:0.85em'>{text}</div>"

    @staticmethod
    def _moves_html(plan: PlanTrack) -> str:
        """The move string, steps done greyed, the current move highlighted."""
        moves, i = plan.moves, plan.index
        if not moves:
            return "<i>The target is assembled already: the plan has no steps.</i>"
        lo, hi = 0, len(moves)
        if len(moves) > MOVE_WINDOW:
            lo = max(0, min(i - MOVE_WINDOW // 2, len(moves) - MOVE_WINDOW))
            hi = lo + MOVE_WINDOW
        done = moves[lo : max(lo, i - 1)]
        cur = moves[i - 1] if i >= 1 and i - 1 >= lo else ""
        todo = moves[max(lo, i) : hi]
        parts = ["…" if lo > 0 else "",
                 f"<span style='color:#999'>{done}</span>",
                 f"<span style='background:#ffd54a;color:#000;font-weight:bold;border-radius:2px;padding:0 1px'>{cur}</span>" if cur else "",
                 todo,
                 "…" if hi < len(moves) else ""]
        return ("<div style='font-family:monospace;font-size:0.95em;word-break:break-all;line-height:1.5'>"
                f"<b>Moves</b> ({len(moves)}): " + "".join(parts) + "</div>")

    # -- jobs ------------------------------------------------------------------------------------
    def watch_job(self, job_id: str, base: Instance | None, prefix: str) -> None:
        """Follow a job's status live; when it is solved, load its plan."""
        with self.cond:
            self.job_id = str(job_id)
        threading.Thread(target=self._poll_job, args=(str(job_id), base, prefix), daemon=True,
                         name=f"tilt-viewer-job-{job_id}").start()

    def _poll_job(self, job_id: str, base: Instance | None, prefix: str) -> None:
        job: dict = {}
        while not self.closed and self.job_id == job_id:
            try:
                job = self.api.job(job_id)
            except ServiceError as e:
                self.job_html.content = f"<span style='color:#b00020'>{html.escape(str(e))}</span>"
                time.sleep(2.0)
                continue
            self.job = job
            self._show_job(job_id, job)
            if str(job.get("status")) in TERMINAL:
                if job.get("status") != "solved":
                    self.client.add_notification(f"Job {job_id}: {job.get('status')}", str(job.get("reason") or "no plan"),
                                                 color="orange", auto_close_seconds=10.0)
                break
            time.sleep(0.5)
        if self.closed or self.job_id != job_id or job.get("status") != "solved" or base is None:
            return
        try:
            sol = self.api.solution(job_id)
            start = sol.get("tiles") or job.get("tiles")
            if start and not prefix:  # the job was given its own start positions
                base = base.with_positions([tuple(c) for c in start])
            plan = PlanTrack.of(base, str(sol.get("moves", "")), prefix, job_id)
        except (ServiceError, MoveError) as e:
            self.job_html.content = f"<span style='color:#b00020'>{html.escape(str(e))}</span>"
            return
        plan.verified = bool(sol.get("verified", verify(base, plan.moves)))
        self._load_plan(plan)

    def _show_job(self, job_id: str, job: dict) -> None:
        """The job's live status: state, time, nodes, best heuristic value, best plan so far, progress bar;
        a solved job's length with what its lower bound says of it."""
        status = str(job.get("status", "?"))
        prog = job.get("progress") or {}
        result = job.get("result") or {}
        colour = {"solved": "#1b7f3a", "running": "#1565c0"}.get(status, "#b00020" if status in TERMINAL else "#555")
        bits = [f"<b>Job {html.escape(job_id)}</b>", html.escape(str(job.get("planner", ""))),
                f"<b style='color:{colour}'>{html.escape(status)}</b>"]
        if status == "queued" and job.get("queue_position"):
            bits[-1] += f" (#{job['queue_position']})"
        if prog.get("phase"):
            bits.append(html.escape(str(prog["phase"])))
        elapsed = prog.get("elapsed", result.get("seconds"))
        if isinstance(elapsed, (int, float)):
            bits.append(f"{elapsed:.1f} s")
        nodes = prog.get("nodes", result.get("nodes"))
        if isinstance(nodes, (int, float)):
            bits.append(f"{int(nodes):,} nodes")
        if prog.get("best_h") is not None and status not in TERMINAL:
            bits.append(f"best h {html.escape(str(prog['best_h']))}")
        if prog.get("length") is not None and status not in TERMINAL:
            bits.append(f"best plan {int(prog['length'])} steps")
        if status == "solved" and result.get("length") is not None:
            bound = result.get("lower_bound")
            bits.append(f"{result['length']} steps" + (" (shortest)" if bound == result["length"] else
                                                         f" (none under {bound})" if bound is not None else ""))
        reason = job.get("reason") or result.get("reason")
        if reason and status != "solved" and str(reason) != status:
            bits.append(html.escape(str(reason)))
        self.job_html.content = "<div style='font-size:0.85em'>" + " · ".join(b for b in bits if b) + "</div>"
        running = status not in TERMINAL
        self.cancel_button.visible = running
        self.job_progress.visible = running
        timeout = job.get("timeout_s")
        if running:
            frac = elapsed / timeout if isinstance(elapsed, (int, float)) and isinstance(timeout, (int, float)) and timeout > 0 else 0.0
            self.job_progress.value = float(max(0.0, min(100.0, 100.0 * frac)))

    def _load_plan(self, plan: PlanTrack) -> None:
        with self.cond:
            self.plan = plan
            start = plan.frames[0].xy
            if self.active == "hand" and self.hand is not None and self.hand.current.frame.xy == start and not self._queue:
                self.active = "plan"  # the board shows the plan's start already
            self._refresh_plan()
        note = f"{plan.last} step{'s' * (plan.last != 1)}" + (", verified" if plan.verified else "")
        if not plan.assembles:
            note += " (does not assemble the target here!)"
        self.client.add_notification("Plan ready", note + ". Press Play.", color="blue", auto_close_seconds=6.0)

    def cancel_job(self) -> None:
        job_id = self.job_id
        if job_id is None:
            return
        try:
            self.api.cancel(job_id)
        except ServiceError as e:
            self.client.add_notification("Cancel failed", str(e), color="red", auto_close_seconds=8.0)

    def solve_from_here(self) -> str | None:
        """Submit a job for the configuration shown; returns its id."""
        with self.cond:
            if self.instance is None or self.hand is None:
                return None
            if self.active == "plan" and self.plan is not None:
                frame, path = self.plan.frame, self.plan.path
            else:
                frame, path = self.hand.current.frame, self.hand.current.path
            base = self.instance.with_positions(frame.xy)
            planner = str(self.planner_dropdown.value)
            timeout = float(self.timeout_number.value)
        self.solve_status.content = "<div style='font-size:0.85em'><i>Submitting…</i></div>"
        try:
            job_id = self.viewer.submit_from(self.board_id, base, planner, timeout, moved=bool(path), api=self.api)
        except ServiceError as e:
            self.solve_status.content = f"<span style='color:#b00020'>{html.escape(str(e))}</span>"
            return None
        self.solve_status.content = (f"<div style='font-size:0.85em'>Job {html.escape(job_id)} submitted "
                                     f"(<a href='{html.escape(self.viewer.job_url(job_id))}' target='_blank'>its own page</a>); "
                                     "its status shows under Plan.</div>")
        self.watch_job(job_id, base, path)
        return job_id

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

    def shown(self) -> Frame | None:
        """The last configuration drawn completely (after its motion)."""
        return self._shown

    def idle(self) -> bool:
        """True when no motion is queued or playing."""
        with self.lock:
            return not self._queue and not self._busy and not (self.playing and self.active == "plan")

    # -- motion ------------------------------------------------------------------------------
    _busy = False

    def _enqueue(self, tr: Transition, step_s: float, interrupt: bool = False) -> None:
        """Queue motion (caller holds the lock); ``interrupt`` drops what is queued."""
        if interrupt:
            self._queue.clear()
            self._abort = True
        self._queue.append((tr, step_s))
        self.cond.notify_all()

    def _next(self) -> tuple[Transition, float] | None:
        """The next motion to draw: queued motion first, then the next plan step."""
        if self._queue:
            return self._queue.popleft()
        if self.playing and self.active == "plan" and self.plan is not None:
            plan = self.plan
            if plan.index >= plan.last:
                self.playing = False
                self._refresh_play_button()
                return None
            tr = plan.go(plan.index + 1)
            self._refresh_plan()
            if plan.index >= plan.last:
                self.playing = False
                self._refresh_play_button()
            return (tr, 1.0 / max(0.1, self.speed)) if tr is not None else None
        return None

    def _run(self) -> None:
        while True:
            with self.cond:
                item = None
                while not self.closed:
                    item = self._next()
                    if item is not None:
                        break
                    self._busy = False
                    self.cond.wait(0.5)
                if self.closed:
                    return
                self._busy = True
                self._abort = False
                pending = len(self._queue)
            tr, step_s = item
            try:
                self._animate(tr, step_s / (1 + pending))
            except Exception:  # a drawing error must not end the tab's motion for good
                if self.closed:
                    return
                log.exception("viewer session %s: drawing failed", self.client.client_id)

    def _animate(self, tr: Transition, step_s: float) -> None:
        scene = self.scene
        if scene is None:
            return
        path = np.array(tr.path, dtype=np.float32).reshape(len(tr.path), -1, 2)
        k = len(path) - 1
        if k >= 1 and step_s > 0 and not np.array_equal(path[0], path[-1]):
            keep = bonds_of(scene.instance, tr.final)
            if self._shown is not None:
                keep &= bonds_of(scene.instance, self._shown)
            scene.set_bonds(keep)
            t0 = time.monotonic()
            while not self._abort and not self.closed:
                u = (time.monotonic() - t0) / step_s
                if u >= k:
                    break
                i = int(u)
                f = u - i
                if k == 1:
                    f = _smooth(f)
                scene.place(path[i] + (path[i + 1] - path[i]) * f)
                time.sleep(1.0 / FPS)
        if self.closed:
            return
        with self.lock:
            if self.scene is not scene:
                return
            scene.show(tr.final)
            self._shown = tr.final
        self._after_shown(tr.final)

    def _after_shown(self, frame: Frame) -> None:
        if frame.assembled and not self._was_assembled:
            with self.lock:
                steps = len(self.plan.path) if self.active == "plan" and self.plan else len(self.hand.current.path) if self.hand else 0
            self.client.add_notification("Target assembled", f"The target polyomino stands at its place after {steps} steps.",
                                         color="green", auto_close_seconds=10.0)
        self._was_assembled = frame.assembled
