"""The viewer's workbench panels: new boards, example boards, exports, plans compared.

Each panel is a folder of one tab's GUI and acts through that tab's
:class:`~app.viewer.session.Session` and its API client: boards are made
through ``POST /api/boards``, pictures and animations come from the export
routes, plans from the jobs' solutions. The board editor lives in
:mod:`app.viewer.editor`.
"""

from __future__ import annotations

import html
import json
import logging
import random
import threading
import time
from importlib import resources
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

from tiltcore import formats, render
from tiltcore.generate import INSTANCE_SETS

from .api import ServiceError
from .scene import BoardScene, fit_camera
from .tracks import PlanTrack

if TYPE_CHECKING:
    from .session import Session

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
#: The second board of a comparison stands this many cells east of the first.
COMPARE_GAP = 2.0


def _small(text: str) -> str:
    return f"<div style='font-size:0.85em'>{text}</div>"


def _error(text: str) -> str:
    return f"<div style='font-size:0.85em;color:#b00020'>{html.escape(text)}</div>"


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

    def __init__(self, session: "Session", order: float, expand: bool):
        self.s = session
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
            self.status.content = _small("<i>The service has no boards yet: make one, or add the examples.</i>")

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
        self.preset_html.content = _small(f"<b>{name}</b>: {html.escape(set_grid_text(key))}. "
                                          "Choose again for another member.")

    def parameters(self) -> dict:
        """The generator parameters as the API takes them."""
        return {"board": str(self.board_type.value), "size": int(self.size.value),
                "target_size": int(self.target_size.value), "extra": int(self.extra.value),
                "glues": int(self.glues.value), "fixed": bool(self.fixed.value), "seed": int(self.seed.value)}

    def create(self) -> str | None:
        """Generate a board through the API and open it; its id."""
        params = self.parameters()
        self.status.content = _small("<i>Generating…</i>")
        try:
            board_id = self.s.api.generate_board(params)
        except ServiceError as e:
            self.status.content = _error(str(e))
            return None
        self.status.content = _small(f"Board {html.escape(board_id)} made.")
        self.examples_button.visible = False
        self.s.open_board(board_id)
        return board_id

    def blank(self) -> None:
        """Open the editor on an empty board with a wall around it."""
        self.s.workbench.editor.start_blank(int(self.blank_w.value), int(self.blank_h.value))

    def add_examples(self) -> list[str]:
        """Store the shipped examples through the API and open the first; their ids."""
        ids = []
        try:
            for doc in example_documents():
                ids.append(self.s.api.create_board(formats.from_data(doc)))
        except (ServiceError, formats.FormatError) as e:
            self.status.content = _error(str(e))
            return ids
        self.examples_button.visible = False
        self.status.content = _small(f"{len(ids)} example boards added (ids {html.escape(', '.join(ids))}).")
        if ids:
            self.s.open_board(ids[0])
        return ids


# -- exports ---------------------------------------------------------------------------------


class ExportPanel:
    """The "Export" folder: the board as shown (PNG, SVG) or the plan (GIF, MP4), downloaded."""

    def __init__(self, session: "Session", order: float):
        self.s = session
        gui = session.client.gui
        with gui.add_folder("Export", order=order, expand_by_default=False):
            self.buttons = gui.add_html(_small("PNG and SVG: the board as shown. GIF and MP4: the plan being played "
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
            self.status.content = _error("no board is open")
            return None
        self.status.content = _small(f"<i>Drawing {fmt.upper()}…</i>")
        try:
            name, data = self._picture(fmt) if fmt in ("png", "svg") else self._animation(fmt)
        except (ServiceError, render.RenderError) as e:
            self.status.content = _error(str(e))
            return None
        if data is None:
            return None
        s.client.send_file_download(name, data, save_immediately=True)
        self.last = (name, len(data))
        self.status.content = _small(f"Sent {html.escape(name)} ({len(data) / 1024:.0f} kB).")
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
            self.status.content = _error("nothing to animate: open or solve a job, or make some steps by hand")
            return "", None
        # The hand's path counts from the instance's positions (a job's start included).
        return f"board-{s.board_id}-steps.{fmt}", render.animation_bytes(inst, path, fmt)


# -- plans compared --------------------------------------------------------------------------


class ComparePanel:
    """The "Compare plans" folder: two solved jobs of one board played side by side on one timeline."""

    def __init__(self, session: "Session", order: float):
        self.s = session
        gui = session.client.gui
        self.folder = gui.add_folder("Compare plans", order=order, expand_by_default=False)
        with self.folder:
            self.a = gui.add_dropdown("Plan A", ("(refresh)",))
            self.b = gui.add_dropdown("Plan B", ("(refresh)",))
            self.group = gui.add_button_group("Jobs", ("Refresh jobs",))
            self.compare_button = gui.add_button("Compare plans", icon=viser.Icon.COLUMNS)
            self.play = gui.add_button("Play both", icon=viser.Icon.PLAYER_PLAY, visible=False)
            self.timeline_holder = gui.add_html("")
            self.status = gui.add_html("")
            self.stop_button = gui.add_button("Stop comparing", visible=False)
        self.gui = gui
        self.timeline: Any = None
        self._jobs: dict[str, str] = {}
        self.tracks: list[PlanTrack] = []
        self.jobs: list[dict] = []
        self.scenes: list[BoardScene] = []
        self.labels: list[Any] = []
        self.index = 0
        self.playing = False
        self.active = False
        self._thread: threading.Thread | None = None
        self._lock = threading.RLock()
        self.group.on_click(lambda e: self.refresh())
        self.compare_button.on_click(lambda e: self.compare())
        self.play.on_click(lambda e: self.toggle())
        self.stop_button.on_click(lambda e: self.stop())

    def refresh(self) -> None:
        """List the solved jobs of the open board."""
        if self.s.board_id is None:
            return
        try:
            jobs = self.s.api.solved_jobs(self.s.board_id)
        except ServiceError as e:
            self.status.content = _error(str(e))
            return
        self._jobs = {}
        for j in jobs:
            length = (j.get("result") or {}).get("length")
            label = f"job {j['id']}: {j.get('planner')}, {length} steps"
            self._jobs[label] = str(j["id"])
        labels = tuple(self._jobs) or ("(no solved jobs)",)
        self.a.options = labels
        self.b.options = labels
        if len(labels) > 1:
            self.a.value, self.b.value = labels[0], labels[1]
        self.status.content = _small(f"{len(self._jobs)} solved job{'s' * (len(self._jobs) != 1)} of this board.")

    def compare(self, job_a: str | None = None, job_b: str | None = None) -> bool:
        """Draw the two plans' boards side by side and put both on one timeline."""
        s = self.s
        ja = job_a or self._jobs.get(str(self.a.value))
        jb = job_b or self._jobs.get(str(self.b.value))
        if ja is None or jb is None:
            self.status.content = _error("pick two solved jobs of this board (Refresh jobs lists them)")
            return False
        try:
            base, _ = s.api.board(s.board_id) if s.board_id else (s.instance, {})
            tracks, jobs = [], []
            for jid in (ja, jb):
                job = s.api.job(jid)
                sol = s.api.solution(jid)
                start = sol.get("tiles") or job.get("tiles")
                inst = base.with_positions([tuple(c) for c in start]) if start else base
                tracks.append(PlanTrack.of(inst, str(sol.get("moves", "")), "", jid))
                jobs.append(job)
        except ServiceError as e:
            self.status.content = _error(str(e))
            return False
        self.stop(reload=False)
        s.leave_board_view()
        self.tracks, self.jobs, self.index, self.active = tracks, jobs, 0, True
        w, h = base.board.width, base.board.height
        client = s.client
        for k, tr in enumerate(tracks):
            scene = BoardScene(client, base.with_positions(list(tr.frames[0].xy)),
                               prefix=f"/compare/{'ab'[k]}", offset=k * (w + COMPARE_GAP))
            scene.show(tr.frames[0])
            self.scenes.append(scene)
            self.labels.append(client.scene.add_label(f"/compare/{'ab'[k]}/label", "",
                                                      position=(k * (w + COMPARE_GAP) + w / 2, 0.6, 0.0),
                                                      anchor="bottom-center"))
        fit_camera(client, 2 * w + COMPARE_GAP, h + 1.5)
        last = max(t.last for t in tracks)
        short = min(range(2), key=lambda k: tracks[k].last)
        marks = ((tracks[short].last, f"{'AB'[short]} ends"),) if tracks[0].last != tracks[1].last else None
        with self.folder:  # the slider is made anew: its marks are fixed when it is made
            self.timeline = self.gui.add_slider("Compare step", 0, max(1, last), 1, 0, marks=marks,
                                                order=self.timeline_holder.order)
        self.timeline.on_update(self._on_timeline)
        self.play.visible = self.stop_button.visible = True
        self._show()
        self._thread = threading.Thread(target=self._run, daemon=True, name="tilt-viewer-compare")
        self._thread.start()
        return True

    def _on_timeline(self, event: Any) -> None:
        if event.client is None:
            return
        self.playing = False
        self.go(int(event.target.value))

    def go(self, index: int, slide_s: float = 0.0) -> None:
        """Both plans to step ``index`` (each stops at its own end); ``slide_s``: tiles slide there."""
        with self._lock:
            if not self.tracks:
                return
            self.index = max(0, min(int(index), max(t.last for t in self.tracks)))
            moves = []
            for t in self.tracks:
                before = np.array(t.frame.xy, np.float32).reshape(-1, 2)
                t.go(min(self.index, t.last))
                moves.append((before, np.array(t.frame.xy, np.float32).reshape(-1, 2)))
            scenes, frames = list(self.scenes), [t.frame for t in self.tracks]
        if slide_s > 0:
            t0 = time.monotonic()
            while self.active:
                u = (time.monotonic() - t0) / slide_s
                if u >= 1:
                    break
                f = u * u * (3 - 2 * u)
                for scene, (a, b) in zip(scenes, moves):
                    if not np.array_equal(a, b):
                        scene.place(a + (b - a) * f)
                time.sleep(1 / 30)
        for scene, frame in zip(scenes, frames):
            scene.show(frame)
        self._show()

    def toggle(self) -> None:
        """Play both plans from the current step (from the start once both have ended), or pause."""
        if not self.tracks:
            return
        if not self.playing and self.index >= max(t.last for t in self.tracks):
            self.go(0)
        self.playing = not self.playing
        self.play.label = "Pause" if self.playing else "Play both"

    def counters(self) -> list[str]:
        """Each plan's counter: planner, step shown, length, and whether it has ended."""
        out = []
        for k, (t, job) in enumerate(zip(self.tracks, self.jobs)):
            text = f"{'AB'[k]} · job {job.get('id')} · {job.get('planner')} · step {t.index} of {t.last}"
            if t.index >= t.last:
                text += " · ended" + (", assembled" if t.frame.assembled else "")
            out.append(text)
        return out

    def _show(self) -> None:
        counters = self.counters()
        for label, text in zip(self.labels, counters):
            label.text = text
        lengths = [t.last for t in self.tracks]
        note = ""
        if lengths[0] != lengths[1]:
            short = int(np.argmin(lengths))
            note = (f"<br><b>{'AB'[short]}</b> is shorter: it ends at step {lengths[short]}, "
                    f"{abs(lengths[0] - lengths[1])} before {'AB'[1 - short]}.")
        else:
            note = "<br>Both plans have the same length."
        self.status.content = _small("<br>".join(html.escape(c) for c in counters) + note)
        if self.timeline is not None and int(self.timeline.value) != self.index:
            self.timeline.value = self.index

    def _run(self) -> None:
        while self.active and not self.s.closed:
            if not self.playing:
                time.sleep(0.05)
                continue
            tracks = self.tracks
            if not tracks:
                break
            last = max(t.last for t in tracks)
            if self.index >= last:
                self.playing = False
                self.play.label = "Play both"
                continue
            step_s = 1.0 / max(0.5, self.s.speed)
            self.go(self.index + 1, slide_s=min(0.35, 0.8 * step_s))
            time.sleep(max(0.0, step_s - min(0.35, 0.8 * step_s)))

    def stop(self, reload: bool = True) -> None:
        """Leave the comparison; the board comes back (``reload``)."""
        was = self.active
        self.active = self.playing = False
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(2.0)
        self._thread = None
        for scene in self.scenes:
            scene.remove()
        for label in self.labels:
            label.remove()
        self.scenes, self.labels = [], []
        if self.timeline is not None:
            self.timeline.remove()
            self.timeline = None
        self.play.visible = self.stop_button.visible = False
        self.play.label = "Play both"
        if was:
            self.status.content = ""
        if was and reload and self.s.board_id is not None:
            self.s.open_board(self.s.board_id)


class Workbench:
    """The workbench panels of one tab."""

    def __init__(self, session: "Session", front_page: bool):
        from .editor import EditorPanel

        self.new_board = NewBoardPanel(session, order=0.3 if front_page else 6, expand=front_page)
        self.export = ExportPanel(session, order=4.5)
        self.compare = ComparePanel(session, order=3.5)
        self.editor = EditorPanel(session, order=5.5)

    def read_only(self) -> None:
        """A browser whose token may not create boards: the buttons that would are off, and say why."""
        nb, ed = self.new_board, self.editor
        for b in (nb.create_button, nb.examples_button, ed.save_button):
            b.disabled = True
        ed.may_save = False
        nb.status.content = _small("<i>Making boards needs a token with role write; this one may look, play "
                                   "and tilt.</i>")

    def board_closing(self) -> None:
        """Another board is about to be shown: end the comparison and the editing."""
        self.compare.stop(reload=False)
        self.editor.stop(reload=False)
