"""Helpers of the viewer tests: ports, waiting on Python-side state, a small
board, the running service, and tabs whose viewer sessions can be found."""

from __future__ import annotations

import socket
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import httpx

CHROMIUM = Path("/usr/bin/chromium")
#: Software WebGL (SwiftShader) renders the scene headless; tests run as root. The page's own
#: content is rasterized and composited on the CPU: through SwiftShader, rasterizing cost the GPU
#: process a third more, and compositing more than half of what a page load costs it.
CHROMIUM_ARGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox",
                 "--disable-gpu-rasterization", "--disable-gpu-compositing"]
#: A laptop's window: every frame SwiftShader draws costs CPU by the pixel (960x600 puts tiles under the panel).
VIEWPORT = {"width": 1152, "height": 720}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(predicate: Callable[[], Any], timeout: float = 30.0, what: str = "condition") -> Any:
    """Poll ``predicate`` until it returns something truthy; fail after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")
        time.sleep(0.05)


def domino_doc(name: str = "domino") -> dict:
    """An 8x5 board with walls: tiles glued A|B meet in the target after four steps E.

    A third, glueless tile rides along in the bottom row.
    """
    return {
        "format": "tilt", "version": 1, "name": name,
        "board": {"width": 8, "height": 5,
                  "rows": ["########", "#......#", "#.#....#", "#......#", "########"]},
        "glue_rules": {"pairs": [["A", "B"]], "reflexive": False},
        "tiles": [{"x": 1, "y": 1, "glues": [None, "A", None, None]},
                  {"x": 3, "y": 1, "glues": [None, None, None, "B"]},
                  {"x": 1, "y": 3, "glues": [None, None, None, None]}],
        "target": [[5, 1], [6, 1]],
    }


@dataclass
class Service:
    """The running service: its URL, an HTTP client on /api, and its viewer."""

    url: str
    http: httpx.Client
    viewer: Any

    def board(self, doc: dict) -> dict:
        r = self.http.post("/boards", json=doc)
        assert r.status_code == 201, r.text
        return r.json()

    def solved_job(self, board_id: int, planner: str = "bfs") -> dict:
        r = self.http.post("/jobs", json={"board_id": board_id, "planner": planner, "timeout_s": 60})
        assert r.status_code == 202, r.text
        job_id = r.json()["id"]

        def done() -> dict | None:
            job = self.http.get(f"/jobs/{job_id}").json()
            return job if job["status"] not in ("queued", "running") else None

        job = wait_for(done, 90, f"job {job_id} to finish")
        assert job["status"] == "solved", job
        return job


class Pages:
    """Browser tabs kept for the whole session: a tab a test is done with goes back to
    ``about:blank`` and serves the next test, which saves it starting a renderer and
    compiling the viewer's scripts again (half of what opening a link costs)."""

    def __init__(self, browser: Any):
        self.browser = browser
        self.free: list = []

    def take(self) -> Any:
        return self.free.pop() if self.free else self.browser.new_page(viewport=VIEWPORT)

    def give_back(self, page: Any) -> None:
        try:
            page.goto("about:blank")
        except Exception:  # a tab that cannot even leave its page is not reused
            page.close()
            return
        self.free.append(page)


class Tabs:
    """Opens viewer links in browser tabs and finds each tab's viewer session."""

    def __init__(self, pages: Pages, viewer: Any):
        self.pages = pages
        self.viewer = viewer
        self.open_pages: list = []

    def open(self, url: str, timeout: float = 60.0) -> tuple[Any, Any]:
        """A tab on ``url``; returns the page and its (opened) viewer session."""
        known = set(self.viewer.sessions)
        page = self.pages.take()
        self.open_pages.append(page)
        page.goto(url)

        def session() -> Any:
            fresh = [s for cid, s in list(self.viewer.sessions.items()) if cid not in known]
            return next((s for s in fresh if s.ready.is_set()), None)

        s = wait_for(session, timeout, f"a viewer session for {url}")
        if s.error is None:
            close_notices(page)
        return page, s

    def open_ok(self, url: str, timeout: float = 60.0) -> tuple[Any, Any]:
        """Like :meth:`open`, for a link that must open without an error."""
        page, s = self.open(url, timeout)
        assert s.error is None, s.error
        return page, s

    def close(self) -> None:
        for p in self.open_pages:
            self.pages.give_back(p)


def close_notices(page: Any) -> None:
    """Close the notifications (the software-WebGL notice sits over the board's corner)."""
    buttons = page.locator(".mantine-Notification-closeButton")
    try:
        buttons.first.wait_for(timeout=3000)
    except Exception:
        return
    for _ in range(buttons.count()):
        try:
            buttons.first.click(timeout=2000)
        except Exception:
            break
