"""The "Compare plans" folder of one tab: two plans of one board side by side on one timeline.

:class:`ComparePanel` offers the board's kept plans (shortest first: those
solved jobs found, uploaded ones, those saved from tilting by hand) and the
solved jobs that started elsewhere; it takes the tab's board off the scene,
draws the board twice (the second one east of the first), one plan on each,
and plays both on one slider; each plan stops at its own end. It knows its
tab only through :class:`~app.viewer.host.PanelHost`.
"""

from __future__ import annotations

import html
import threading
import time
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

from .api import ServiceError
from .markup import error_html, note_html
from .scene import BoardScene, fit_camera
from .tracks import PlanTrack

if TYPE_CHECKING:
    from .host import PanelHost

#: The second board of a comparison stands this many cells east of the first.
COMPARE_GAP = 2.0


def plan_choice(plan: dict) -> dict:
    """A kept plan as the dropdowns offer it: its key, label and who made it."""
    who = plan.get("planner") or plan.get("name") or plan.get("source")
    origin = f"job {plan['job_id']}" if plan.get("job_id") else plan.get("source")
    return {"key": f"plan:{plan['id']}", "title": f"plan {plan['id']}", "who": who, "job_id": plan.get("job_id"),
            "label": f"plan {plan['id']}: {plan.get('length')} steps, {who} ({origin})"}


def job_choice(job: dict) -> dict:
    """A solved job from a start of its own (its plan is no plan of the board's start)."""
    length = (job.get("result") or {}).get("length")
    return {"key": f"job:{job['id']}", "title": f"job {job['id']}", "who": job.get("planner"), "job_id": job["id"],
            "label": f"job {job['id']}: {job.get('planner')}, {length} steps, from its own start"}


class ComparePanel:
    """The "Compare plans" folder: two plans of one board played side by side on one timeline."""

    def __init__(self, session: "PanelHost", order: float):
        self.s = session
        gui = session.client.gui
        self.folder = gui.add_folder("Compare plans", order=order, expand_by_default=False)
        with self.folder:
            self.a = gui.add_dropdown("Plan A", ("(refresh)",))
            self.b = gui.add_dropdown("Plan B", ("(refresh)",))
            self.group = gui.add_button_group("Plans", ("Refresh plans",))
            self.compare_button = gui.add_button("Compare plans", icon=viser.Icon.COLUMNS)
            self.play = gui.add_button("Play both", icon=viser.Icon.PLAYER_PLAY, visible=False)
            self.timeline_holder = gui.add_html("")
            self.status = gui.add_html("")
            self.stop_button = gui.add_button("Stop comparing", visible=False)
        self.gui = gui
        self.timeline: Any = None
        self._choices: dict[str, dict] = {}
        self.tracks: list[PlanTrack] = []
        self.picked: list[dict] = []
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
        """List the open board's plans, and its solved jobs that started elsewhere."""
        if self.s.board_id is None:
            return
        try:
            found = [plan_choice(p) for p in self.s.api.plans(self.s.board_id)]
            found += [job_choice(j) for j in self.s.api.solved_jobs(self.s.board_id) if j.get("tiles")]
        except ServiceError as e:
            self.status.content = error_html(str(e))
            return
        self._choices = {c["label"]: c for c in found}
        labels = tuple(self._choices) or ("(no plans yet)",)
        self.a.options = labels
        self.b.options = labels
        if len(labels) > 1:
            self.a.value, self.b.value = labels[0], labels[1]
        n = len(self._choices)
        self.status.content = note_html(f"{n} plan{'s' * (n != 1)} of this board, shortest first.")

    def _track(self, base: Any, choice: dict) -> PlanTrack:
        """The plan of a choice on its board: a kept plan from the start, a job's from its own start."""
        kind, ident = choice["key"].split(":")
        if kind == "plan":
            job = str(choice["job_id"]) if choice["job_id"] else None
            return PlanTrack.of(base, str(self.s.api.plan(self.s.board_id, ident).get("moves", "")), "", job)
        sol = self.s.api.solution(ident)
        start = sol.get("tiles") or self.s.api.job(ident).get("tiles")
        inst = base.with_positions([tuple(c) for c in start]) if start else base
        return PlanTrack.of(inst, str(sol.get("moves", "")), "", ident)

    def compare(self, first: str | None = None, second: str | None = None) -> bool:
        """Draw the two plans' boards side by side and put both on one timeline (labels of the dropdowns by default)."""
        s = self.s
        picked = [self._choices.get(label or str(box.value)) for label, box in ((first, self.a), (second, self.b))]
        if None in picked or s.board_id is None:
            self.status.content = error_html("pick two plans of this board (Refresh plans lists them)")
            return False
        try:
            base, _ = s.api.board(s.board_id)
            tracks = [self._track(base, c) for c in picked]
        except ServiceError as e:
            self.status.content = error_html(str(e))
            return False
        self.stop(reload=False)
        s.leave_board_view()
        self.tracks, self.picked, self.index, self.active = tracks, picked, 0, True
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
        """Each plan's counter: which plan, who made it, step shown, length, and whether it has ended."""
        out = []
        for k, (t, c) in enumerate(zip(self.tracks, self.picked)):
            text = f"{'AB'[k]} · {c['title']} · {c['who']} · step {t.index} of {t.last}"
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
        self.status.content = note_html("<br>".join(html.escape(c) for c in counters) + note)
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
