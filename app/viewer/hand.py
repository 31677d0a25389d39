"""Tilting by hand in a tab: the tilt buttons, full tilt, undo, redo, reset, typed scripts, saved plans.

:class:`HandTilting` adds the "Tilt by hand" folder to a tab. A step by hand
starts from what the board shows, so tilting while a plan is shown carries on
from the plan's playhead (the hand history is rebased there). The steps so far
can be kept as a plan of the board, and the step counter stands beside the
board's record: the best known length and the bound no plan goes below.
"""

from __future__ import annotations

import html
from typing import Any, Callable

import viser

from tiltcore.sim import MoveError

from .api import ServiceError
from .playback import Playback
from .tracks import HandTrack, Transition

HAND_STEP_S = 0.2  # one step by hand
TILT_TOTAL_S = 1.2  # a full tilt never takes longer than this on screen


class HandTilting(Playback):
    """A tab's hand history on top of its plan playback."""

    def _build_hand_controls(self) -> None:
        """The hand's widgets, in the open "Tilt by hand" folder."""
        gui = self.client.gui
        self.tilt_group = gui.add_button_group("Tilt", ("N", "E", "S", "W"), hint="or the arrow keys")
        self.full_tilt_box = gui.add_checkbox("Full tilt", False, hint="repeat the step until nothing moves")
        self.history_group = gui.add_button_group("History", ("Undo", "Redo", "Reset"))
        self.moves_text = gui.add_text("Steps so far", "", hint="copy them, or type a script to replay it: "
                                       "NNE, (NESW)x5 repeats, N* tilts fully")
        self.hand_status = gui.add_html("")
        self.plan_name = gui.add_text("Plan name", "", hint="what to call the plan when you save your steps")
        self.save_plan_button = gui.add_button("Save my steps as a plan", icon=viser.Icon.DEVICE_FLOPPY,
                                               hint="the service replays them and keeps them if they assemble the target")
        self.save_plan_button.on_click(lambda e: self.save_plan())
        self.tilt_group.on_click(lambda e: self.tilt(e.target.value))
        self.history_group.on_click(lambda e: {"Undo": self.undo, "Redo": self.redo, "Reset": self.reset}[e.target.value]())
        self.full_tilt_box.on_update(lambda e: setattr(self, "full_tilt", bool(e.target.value)))
        self.moves_text.on_update(self._on_moves_text)

    def _take_hand(self) -> HandTrack:
        """Make the hand history current, starting from what the board shows."""
        assert self.hand is not None
        if self.active == "plan" and self.plan is not None:
            self.hand.rebase(self.plan.frame, self.plan.path)
            self.playing = False
            self._refresh_play_button()
        self.active = "hand"
        return self.hand

    def _queue_hand(self, tr: Transition, longest_step_s: float) -> None:
        """Queue a move by hand: one step at its own pace, a full tilt's steps faster."""
        k = len(tr.path) - 1
        self._enqueue(tr, HAND_STEP_S if k == 1 else min(longest_step_s, TILT_TOTAL_S / k))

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
            self._queue_hand(tr, 0.09)
            self._refresh_hand()
            return True

    def undo(self) -> None:
        """Take back the last move by hand."""
        self._walk_history(HandTrack.undo)

    def redo(self) -> None:
        """Make again the last move by hand taken back."""
        self._walk_history(HandTrack.redo)

    def _walk_history(self, step: Callable[[HandTrack], Transition | None]) -> None:
        with self.cond:
            if self.hand is None or self.scene is None:
                return
            tr = step(self._take_hand())
            if tr is not None:
                self._queue_hand(tr, 0.06)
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

    def save_plan(self) -> dict | None:
        """Keep the steps from the board's start to what it shows as a plan of the board; the plan kept, or None."""
        with self.cond:
            if self.hand is None or self.board_id is None or self.scene is None:
                return None
            board_id, path, name = self.board_id, self.shown_path(), str(self.plan_name.value).strip() or None
            elsewhere = self.start is not None
        if elsewhere:
            self.hand_status.content = self._hand_status_html(
                note="this board opened at a job's own start: plans count from the board's start")
            return None
        try:
            plan = self.api.upload_plan(board_id, path, name)
            record = self.api.record(board_id)
        except ServiceError as e:  # a plan that does not assemble the target: the service says why
            self.hand_status.content = self._hand_status_html(note=f"not saved: {e.problem}")
            return None
        with self.cond:
            if self.board_id == board_id:
                self.record = record
            self.hand_status.content = self._hand_status_html(note=f"saved as plan {plan['id']} ({plan['length']} steps)")
        return plan

    def _record_text(self) -> str:
        """`` · best known 21 · none shorter than 19`` from the board's record, if it has one (and the tab shows its start)."""
        if self.start is not None:
            return ""
        best, bound = self.record.get("best_length"), self.record.get("lower_bound")
        text = f" · best known {best}" if best is not None else ""
        if bound is not None:
            text += " · optimal" if self.record.get("closed") else f" · none shorter than {bound}"
        return text

    def _hand_status_html(self, note: str = "") -> str:
        assert self.hand is not None
        entry = self.hand.current
        steps = len(entry.path)
        moves = self.hand.index
        text = f"{steps} step{'s' * (steps != 1)}" + self._record_text()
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
