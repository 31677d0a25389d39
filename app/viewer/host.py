"""The small interfaces that keep the viewer's modules free of import circles.

A tab's panels (new board, export, comparison, editor) need only a few things
of the tab they live in, and a tab needs only a few things of the viewer that
made it. Both are written down here as protocols, so a panel is typed against
:class:`PanelHost` rather than against the concrete session class, and the
session against :class:`ViewerHost` rather than the package's ``Viewer``. The
creator imports what it creates; what is created imports only this module.
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    import viser

    from tiltcore.model import Instance

    from .api import ServiceClient
    from .tracks import HandTrack, PlanTrack


class PanelHost(Protocol):
    """What a panel may read and ask of its tab (``app.viewer.session.Session`` is one)."""

    client: viser.ClientHandle
    api: ServiceClient
    lock: AbstractContextManager[Any]
    closed: bool
    speed: float  # plan playback, steps per second
    board_id: str | None
    instance: Instance | None
    start: list | None  # a job's own start positions, when the board opened at them
    plan: PlanTrack | None
    hand: HandTrack | None

    def configuration(self) -> tuple:
        """The configuration the board shows (or will show once motion ends)."""
        ...

    def shown_path(self) -> str:
        """Steps from the board's initial configuration to what the board shows."""
        ...

    def open_board(self, board_id: str) -> None:
        """Show another board in this tab."""
        ...

    def leave_board_view(self) -> None:
        """Take the board off the scene while a panel draws its own."""
        ...


class ViewerHost(Protocol):
    """What a tab's session asks of the viewer that made it (``app.viewer.Viewer`` is one)."""

    api: ServiceClient

    def job_url(self, job_id: object) -> str:
        """The page that opens this job."""
        ...

    def submit_from(self, board_id: str | None, instance: Instance, planner: str, timeout_s: float,
                    moved: bool, api: ServiceClient | None = None) -> str:
        """Submit a solve job for ``instance``; the job id."""
        ...
