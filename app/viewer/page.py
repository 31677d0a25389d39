"""The viewer page the service serves at ``/viewer/board/{id}`` and ``/viewer/job/{id}``.

It is viser's own single-file client with a short script in front that

- points the client at the viser server's port (viser reads ``?websocket=``),
- answers viser's localStorage read of ``tilt.page`` with this tab's path, so
  the Python side learns per tab which board or job to show (tabs share
  localStorage, so the answer comes from ``location``, never from storage),
- keeps the arrow keys from the camera (viser moves the camera with them) but
  lets them reach the hotkeys that tilt the board; sliders and text fields
  keep their own arrow keys.
"""

from __future__ import annotations

import html
import re
from functools import lru_cache
from pathlib import Path
from typing import Callable

import viser
from fastapi import APIRouter
from fastapi.responses import HTMLResponse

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
  if (!q.has("websocket")) {
    var scheme = location.protocol === "https:" ? "wss://" : "ws://";
    q.set("websocket", scheme + location.hostname + ":%(port)d");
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
    return re.sub(r"<title>.*?</title>", f"<title>{html.escape(title)}</title>", doc, count=1)


def parse_page(path: str | None) -> tuple[str, str] | None:
    """``("board", id)`` or ``("job", id)`` from a viewer page path, else None."""
    if not path:
        return None
    m = re.search(r"/viewer/(board|job)/([^/?#]+)/?$", path)
    return (m.group(1), m.group(2)) if m else None


def make_router(viewer_port: Callable[[], int | None]) -> APIRouter:
    """Routes that serve the viewer page; the path carries the board or job id.

    ``viewer_port`` says where the running scene server listens (None: none runs).
    """
    router = APIRouter(tags=["viewer"])

    def page(title: str) -> HTMLResponse:
        port = viewer_port()
        if port is None:
            return HTMLResponse("<p>The viewer is not running.</p>", status_code=503)
        return HTMLResponse(page_html(port, title), headers={"Cache-Control": "no-store"})

    @router.get("/viewer", response_class=HTMLResponse, summary="Viewer: pick a board")
    def viewer_index() -> HTMLResponse:
        return page("tilt viewer")

    @router.get("/viewer/board/{board_id}", response_class=HTMLResponse, summary="Viewer: one board")
    def viewer_board(board_id: str) -> HTMLResponse:
        return page(f"tilt · board {board_id}")

    @router.get("/viewer/job/{job_id}", response_class=HTMLResponse, summary="Viewer: a job's plan")
    def viewer_job(job_id: str) -> HTMLResponse:
        return page(f"tilt · job {job_id}")

    return router
