"""The viewer page the service serves at ``/viewer/board/{id}`` and ``/viewer/job/{id}``.

It is viser's own single-file client with a short script in front that

- points the client at ``/viewer/ws`` on the page's own origin (viser reads
  ``?websocket=``): the service passes that websocket on to the scene server,
  which listens on loopback only, so a browser needs the API's port alone and
  meets the same token check there as everywhere else,
- answers viser's localStorage read of ``tilt.page`` with this tab's path, so
  the Python side learns per tab which board or job to show (tabs share
  localStorage, so the answer comes from ``location``, never from storage),
- keeps the arrow keys from the camera (viser moves the camera with them) but
  lets them reach the hotkeys that tilt the board; sliders and text fields
  keep their own arrow keys.
"""

from __future__ import annotations

import asyncio
import contextlib
import html
import logging
import re
import socket
import threading
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any, Callable

import viser
from fastapi import APIRouter, WebSocket
from fastapi import Path as PagePath
from fastapi.responses import HTMLResponse

from ..api.deps import MAX_ID

log = logging.getLogger("tilt.viewer")
#: Largest scene message passed on (viser's own limit).
MAX_MESSAGE = 50 * 2**20

PAGE_KEY = "tilt.page"

_SCRIPT = """<script>
(function () {
  var KEY = "%(key)s";
  var getItem = Storage.prototype.getItem;
  Storage.prototype.getItem = function (k) {
    if (typeof k === "string" && k.slice(-KEY.length) === KEY) return location.pathname;
    return getItem.call(this, k);
  };
  var q = new URLSearchParams(location.search);
  if (!q.has("websocket")) {  /* the scene comes through this origin (scene server: loopback port %(port)d) */
    var scheme = location.protocol === "https:" ? "wss://" : "ws://";
    q.set("websocket", scheme + location.host + "/viewer/ws");
    history.replaceState(null, "", location.pathname + "?" + q.toString());
  }
  var ARROWS = {ArrowUp: 1, ArrowDown: 1, ArrowLeft: 1, ArrowRight: 1};
  document.documentElement.addEventListener("keydown", function (e) {
    if (!ARROWS[e.key]) return;
    var t = e.target;
    var own = t && (t.tagName === "INPUT" || t.tagName === "TEXTAREA" || t.tagName === "SELECT" ||
      t.isContentEditable || (t.getAttribute && t.getAttribute("role") === "slider"));
    if (own) { e.stopImmediatePropagation(); return; }
    e.stopPropagation();  /* the hotkeys listen here; the camera listens further up */
  });
})();
</script>"""


@lru_cache(maxsize=1)
def _client_html() -> str:
    return (Path(viser.__file__).parent / "client" / "build" / "index.html").read_text()


def page_html(viser_port: int, title: str) -> str:
    """viser's client page, set up for one board or job on ``viser_port``."""
    doc = _client_html()
    doc = doc.replace("<head>", "<head>" + _SCRIPT % {"key": PAGE_KEY, "port": viser_port}, 1)
    # a function, not a replacement string: re would read backslashes in the title as escapes
    return re.sub(r"<title>.*?</title>", lambda _: f"<title>{html.escape(title)}</title>", doc, count=1)


def parse_page(path: str | None) -> tuple[str, str] | None:
    """``("board", id)`` or ``("job", id)`` from a viewer page path, else None."""
    if not path:
        return None
    m = re.search(r"/viewer/(board|job)/([^/?#]+)/?$", path)
    return (m.group(1), m.group(2)) if m else None


# -- who is behind each scene connection ------------------------------------------------

_callers: dict[int, tuple[Any, str | None]] = {}
_callers_lock = threading.Lock()


def caller_of_port(port: int) -> tuple[Any, str | None] | None:
    """The caller (and token) of the proxied connection that reaches the scene server from ``port``."""
    with _callers_lock:
        return _callers.get(port)


def _bearer_or_cookie(ws: WebSocket) -> str | None:
    from ..auth import COOKIE, bearer

    return bearer(ws.headers.get("authorization")) or ws.cookies.get(COOKIE)


async def proxy_scene(ws: WebSocket, port: int) -> None:
    """Pass a browser's websocket on to the scene server on loopback ``port``, both ways, until either side ends.

    The upstream connection leaves from a port chosen first, so the scene's
    session can tell whose connection it is (:func:`caller_of_port`).
    """
    from websockets.asyncio.client import connect
    from websockets.exceptions import ConnectionClosed

    caller = ws.scope.get("state", {}).get("caller")
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setblocking(False)
    sock.bind(("127.0.0.1", 0))
    local = sock.getsockname()[1]
    with _callers_lock:
        _callers[local] = (caller, _bearer_or_cookie(ws) if getattr(caller, "name", None) else None)
    try:
        try:
            await asyncio.get_running_loop().sock_connect(sock, ("127.0.0.1", port))
            upstream = await connect(f"ws://127.0.0.1:{port}/", sock=sock, subprotocols=ws.scope.get("subprotocols") or None,
                                     compression=None, max_size=MAX_MESSAGE, proxy=None, open_timeout=10)
        except (OSError, asyncio.TimeoutError, Exception) as e:  # the scene server is down or refused us
            log.warning("scene websocket not passed on: %s", e)
            sock.close()
            await ws.close(code=1011)
            return
        await ws.accept(subprotocol=upstream.subprotocol)

        async def down() -> None:
            async for message in upstream:
                if isinstance(message, bytes):
                    await ws.send_bytes(message)
                else:
                    await ws.send_text(message)

        async def up() -> None:
            while True:
                message = await ws.receive()
                if message["type"] == "websocket.disconnect":
                    return
                data = message.get("bytes")
                await upstream.send(data if data is not None else message.get("text") or "")

        tasks = [asyncio.ensure_future(down()), asyncio.ensure_future(up())]
        try:
            await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for t in tasks:
                t.cancel()
            for t in tasks:
                with contextlib.suppress(asyncio.CancelledError, ConnectionClosed, RuntimeError, Exception):
                    await t
            with contextlib.suppress(Exception):
                await upstream.close()
            with contextlib.suppress(Exception):
                await ws.close()
    finally:
        with _callers_lock:
            _callers.pop(local, None)


def make_router(viewer_port: Callable[[], int | None]) -> APIRouter:
    """Routes that serve the viewer page (the path carries the board or job id) and pass its scene websocket on.

    ``viewer_port`` says where the running scene server listens (None: none runs).
    """
    router = APIRouter(tags=["viewer"])

    @router.websocket("/viewer/ws")
    async def viewer_socket(ws: WebSocket) -> None:
        port = viewer_port()
        if port is None:
            await ws.close(code=1013)
            return
        await proxy_scene(ws, port)

    def page(title: str) -> HTMLResponse:
        port = viewer_port()
        if port is None:
            return HTMLResponse("<p>The viewer is not running.</p>", status_code=503)
        return HTMLResponse(page_html(port, title), headers={"Cache-Control": "no-store"})

    @router.get("/viewer", response_class=HTMLResponse, summary="Viewer: pick a board")
    def viewer_index() -> HTMLResponse:
        return page("tilt viewer")

    @router.get("/viewer/board/{board_id}", response_class=HTMLResponse, summary="Viewer: one board")
    def viewer_board(board_id: Annotated[int, PagePath(ge=1, le=MAX_ID)]) -> HTMLResponse:
        return page(f"tilt · board {board_id}")

    @router.get("/viewer/job/{job_id}", response_class=HTMLResponse, summary="Viewer: a job's plan")
    def viewer_job(job_id: Annotated[int, PagePath(ge=1, le=MAX_ID)]) -> HTMLResponse:
        return page(f"tilt · job {job_id}")

    return router
