"""The viewer: a viser scene next to the API that shows boards and plays plans.

:class:`Viewer` runs one viser server (its own thread and port). The service
serves the viewer page through :data:`router` (also ``Viewer.router``) at
``/viewer/board/{id}`` and ``/viewer/job/{id}``, so a link opens that board or
that job's plan directly; every browser tab becomes its own
:class:`~app.viewer.session.Session`. The viewer reads boards and jobs only
through the HTTP API at ``api_url``.
"""

from __future__ import annotations

import contextlib
import io
import logging
import threading

import viser

from tiltcore.model import Instance

from .api import ServiceClient, ServiceError, base_url
from .page import PAGE_KEY, caller_of_port, make_router, parse_page
from .session import Session

__all__ = ["Viewer", "Session", "ServiceError", "router"]

log = logging.getLogger("tilt.viewer")

#: Viewers started in this process and not stopped yet, latest last.
_running: list["Viewer"] = []


def _running_port() -> int | None:
    return next((v.port for v in reversed(_running) if v.port is not None), None)


#: The viewer pages, for the service to include once; they follow whichever
#: viewer runs, so an app whose lifespan starts again keeps working.
router = make_router(_running_port)


class Viewer:
    """The viser scene server for the tilt service, one session per browser tab."""

    def __init__(self, api_url: str, host: str, port: int, token: str | None = None):
        self.api_url = base_url(api_url)
        self.host = host
        self.requested_port = port
        self.port: int | None = None
        self.token = token
        self.api = ServiceClient(self.api_url, token=token)
        self.server: viser.ViserServer | None = None
        self.sessions: dict[int, Session] = {}
        self._lock = threading.Lock()
        self.router = router

    # -- links ---------------------------------------------------------------------
    def board_url(self, board_id: object) -> str:
        """The page that opens this board."""
        return f"{self.api_url}/viewer/board/{board_id}"

    def job_url(self, job_id: object) -> str:
        """The page that opens this job: its live status, then its plan."""
        return f"{self.api_url}/viewer/job/{job_id}"

    @property
    def url(self) -> str:
        """The viewer's front page (pick a board there)."""
        return f"{self.api_url}/viewer"

    # -- life cycle ------------------------------------------------------------------
    def start(self) -> None:
        """Start the viser server (viser moves to the next port if this one is taken)."""
        if self.server is not None:
            return
        # viser's websocket library logs every connection at INFO; the service's log is not the place.
        ws_log = logging.getLogger("websockets")
        if ws_log.level == logging.NOTSET:
            ws_log.setLevel(logging.WARNING)
        # viser prints its own address; people should open the pages under /viewer instead.
        with contextlib.redirect_stdout(io.StringIO()):
            self.server = viser.ViserServer(host=self.host, port=self.requested_port, verbose=False)
        self.port = self.server.get_port()
        # Sent to every tab as it connects, before its session is built: the default
        # HDRI environment costs seconds per page load in software WebGL.
        self.server.scene.configure_environment_map(hdri=None)
        self.server.scene.configure_default_lights(enabled=False, cast_shadow=False)
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        _running.append(self)
        log.info("viewer at %s (scene server on %s:%s)", self.url, self.host, self.port)

    def stop(self) -> None:
        """Stop every session and the viser server; frees the port."""
        if self in _running:
            _running.remove(self)
        with self._lock:
            sessions = list(self.sessions.values())
            self.sessions.clear()
        for s in sessions:
            s.close()
        if self.server is not None:
            with contextlib.redirect_stdout(io.StringIO()):
                self.server.stop()
            self.server = None
        self.port = None
        self.api.close()
        self.api = ServiceClient(self.api_url, token=self.token)

    def _browser(self, client: viser.ClientHandle) -> tuple[object, str | None] | None:
        """The caller and token behind this scene connection, when it came through /viewer/ws."""
        try:
            conn = self.server._websock_server._live_connections[client.client_id]  # type: ignore[union-attr]
            return caller_of_port(int(conn.remote_address[1]))
        except (AttributeError, KeyError, TypeError, IndexError):
            return None

    def session_for(self, client: viser.ClientHandle) -> tuple[Session, bool]:
        """A new tab's session, calling the API with its browser's token, and whether it may submit jobs.

        Without tokens anyone may; with tokens only a ``write`` or ``admin``
        browser, and a connection that did not come through ``/viewer/ws``
        (so no token is known) only looks, with the viewer's own read token.
        """
        session = Session(self, client)
        browser = self._browser(client)
        caller, token = browser if browser else (None, None)
        if token:  # the browser's own token: its jobs are its own, and the API says what it may do
            session.api = ServiceClient(self.api_url, token=token)
        return session, self.token is None or getattr(caller, "role", "read") in ("write", "admin")

    def _connect(self, client: viser.ClientHandle) -> None:
        session, may_submit = self.session_for(client)
        with self._lock:
            self.sessions[client.client_id] = session
        try:
            path = client.local_storage.get_item(PAGE_KEY, timeout=10.0)
        except (RuntimeError, TimeoutError):
            path = None
        try:
            session.open(parse_page(path))
            if not may_submit:
                session.solve_button.disabled = True
                session.solve_status.content = ("<div style='font-size:0.85em'><i>Solving needs a token with role "
                                                "write; this one may look, play and tilt.</i></div>")
                session.workbench.read_only()
        except Exception as e:  # never leave a tab blank without a word
            log.exception("viewer session %s failed to open %s", client.client_id, path)
            session.ready.set()
            client.add_notification("Viewer error", str(e), color="red")

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
        if session is not None:
            session.close()
            if session.api is not self.api:
                session.api.close()

    # -- jobs -----------------------------------------------------------------------------
    def submit_from(self, board_id: str | None, instance: Instance, planner: str, timeout_s: float,
                    moved: bool, api: ServiceClient | None = None) -> str:
        """Submit a solve job for ``instance`` (a board's tiles possibly moved); the job id.

        A moved configuration goes to the service as the job's start positions
        (``tiles``); a service without that field gets it as a new board.
        ``api`` is the session's client (the browser's token), if it has one.
        """
        api = api or self.api
        if board_id is None:
            return api.submit(api.create_board(instance), planner, timeout_s)
        if not moved:
            return api.submit(board_id, planner, timeout_s)
        tiles = [[t.x, t.y] for t in instance.tiles]
        try:
            return api.submit(board_id, planner, timeout_s, extra={"tiles": tiles})
        except ServiceError as e:
            if e.status != 422 or not e.field.startswith("tiles"):
                raise
        return api.submit(api.create_board(instance), planner, timeout_s)
