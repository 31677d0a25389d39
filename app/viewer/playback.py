"""Playing a plan in a tab: Play and pause, the step buttons, the timeline and the move string.

:class:`Playback` adds the plan's controls (the lower part of the "Plan"
folder) to a tab and moves the plan's playhead. While the plan plays, the
tab's worker asks it for the next step (:meth:`Playback._next_plan_step`).
"""

from __future__ import annotations

from typing import Any, Callable

import viser

from .motion import Motion
from .tracks import PlanTrack, Transition

MOVE_WINDOW = 160  # characters of a long move string shown around the current move


class Playback(Motion):
    """A tab's plan playback on top of its motion."""

    def _build_plan_controls(self) -> None:
        """The plan's widgets, in the open "Plan" folder."""
        gui = self.client.gui
        self.moves_html = gui.add_html("")
        self.play_button = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY, disabled=True)
        self.step_group = gui.add_button_group("Go to", ("Start", "Back", "Next", "End"))
        self.timeline = gui.add_slider("Step", 0, 1, 1, 0, disabled=True)
        self.speed_slider = gui.add_slider("Speed (steps/s)", 0.5, 20.0, 0.5, self.speed)
        self.plan_status = gui.add_html("")
        self.play_button.on_click(lambda e: self.toggle_play())
        self.step_group.on_click(self._on_step_group)
        self.timeline.on_update(self._on_timeline)
        self.speed_slider.on_update(lambda e: setattr(self, "speed", float(e.target.value)))

    def _take_plan(self) -> PlanTrack | None:
        """Make the plan current; the board jumps back to its playhead if needed."""
        if self.plan is None:
            return None
        if self.active != "plan":
            self.active = "plan"
            self._enqueue(Transition((self._target_xy(), self.plan.frame.xy), self.plan.frame), 0.0, interrupt=True)
        return self.plan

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

    def _seek(self, target: Callable[[PlanTrack], int]) -> None:
        """Pause, then move the playhead to the index ``target`` gives for the current one."""
        with self.cond:
            if self.plan is None:
                return
            self.playing = False
            self._refresh_play_button()
            self.go(target(self.plan))

    def _on_step_group(self, event: Any) -> None:
        step = event.target.value
        self._seek(lambda plan: {"Start": 0, "Back": plan.index - 1, "Next": plan.index + 1, "End": plan.last}[step])

    def _on_timeline(self, event: Any) -> None:
        if event.client is None:
            return
        self._seek(lambda plan: int(event.target.value))

    def _next_plan_step(self) -> tuple[Transition, float] | None:
        if not (self.playing and self.active == "plan" and self.plan is not None):
            return None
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
