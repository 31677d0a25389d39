"""Everything one browser tab holds: its board, tracks, job, flags and lock.

:class:`TabState` is the root of the session's parts (motion, playback, hand
tilting, solving, see :mod:`app.viewer.session`): each part is a class that
adds one concern's GUI and behaviour on top of this shared state, so the state
is listed once, here. GUI callbacks change it under :attr:`TabState.cond`.
"""

from __future__ import annotations

import threading
from collections import deque
from typing import TYPE_CHECKING

import viser

from tiltcore.model import Instance
from tiltcore.sim import Frame

from .scene import BoardScene
from .tracks import HandTrack, PlanTrack, Transition

if TYPE_CHECKING:
    from .host import ViewerHost


class TabState:
    """The state of one connected client (browser tab), without any GUI."""

    _busy = False  # the worker is drawing a motion

    def __init__(self, viewer: "ViewerHost", client: viser.ClientHandle):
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
        self.record: dict = {}  # the service's record of the board: best plan, lower bound, ...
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
        self._worker: threading.Thread | None = None
