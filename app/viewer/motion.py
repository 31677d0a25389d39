"""A tab's motion: the queue of transitions and the worker thread that draws them.

GUI callbacks change the tab's state at once (under its lock) and queue the
motion here; one worker thread per tab animates the queue, then the plan being
played (the step :meth:`Motion._next_plan_step` hands it), so a click is
answered immediately and the drawing catches up smoothly.
"""

from __future__ import annotations

import logging
import threading
import time
import warnings

import numpy as np

from tiltcore.sim import Frame

from .scene import bonds_of
from .state import TabState
from .tracks import Transition

log = logging.getLogger("tilt.viewer")

# A tab can close while its worker draws the next frame; viser then warns that the
# update will never be delivered, which is exactly what should happen.
warnings.filterwarnings("ignore", message=r"Queued a \w+ on a closed connection", category=UserWarning)

FPS = 30.0


def _smooth(f: float) -> float:
    return f * f * (3 - 2 * f)


class Motion(TabState):
    """The tab's state plus the worker that moves its tiles on screen."""

    def _start_motion(self) -> None:
        """Start the tab's worker thread (once, when the tab opens)."""
        self._worker = threading.Thread(target=self._run, daemon=True, name=f"tilt-viewer-{self.client.client_id}")
        self._worker.start()

    def shown(self) -> Frame | None:
        """The last configuration drawn completely (after its motion)."""
        return self._shown

    def idle(self) -> bool:
        """True when no motion is queued or playing."""
        with self.lock:
            return not self._queue and not self._busy and not (self.playing and self.active == "plan")

    def _enqueue(self, tr: Transition, step_s: float, interrupt: bool = False) -> None:
        """Queue motion (caller holds the lock); ``interrupt`` drops what is queued."""
        if interrupt:
            self._queue.clear()
            self._abort = True
        self._queue.append((tr, step_s))
        self.cond.notify_all()

    def _target_xy(self) -> tuple:
        """The configuration the board shows once queued motion ends."""
        if self._queue:
            return self._queue[-1][0].final.xy
        return self._shown.xy if self._shown is not None else ()

    def _next_plan_step(self) -> tuple[Transition, float] | None:
        """The plan's next step while it plays (caller holds the lock); playback fills this in."""
        return None

    def _next(self) -> tuple[Transition, float] | None:
        """The next motion to draw: queued motion first, then the next plan step."""
        if self._queue:
            return self._queue.popleft()
        return self._next_plan_step()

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
