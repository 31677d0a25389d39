"""Fixtures for the viewer tests: the real service on free loopback ports, and a
headless Chromium (Debian's ``/usr/bin/chromium``; never a downloaded one).

The service runs in-process under uvicorn with a temporary database, so the
tests can read each browser tab's viewer session from Python (``Viewer.sessions``)
and wait on that state instead of on rendered frames.
"""

from __future__ import annotations

import os
import threading
from typing import Any, Iterator

import httpx
import pytest

from viewer_support import CHROMIUM, CHROMIUM_ARGS, Pages, Service, Tabs, free_port, wait_for


@pytest.fixture(scope="session")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Service]:
    """The real service (app.main) with its viewer, on two free loopback ports."""
    import uvicorn

    from app.main import create_app
    from app.settings import Settings

    db = tmp_path_factory.mktemp("viewer-service") / "tilt.db"
    port = free_port()
    settings = Settings.from_env({}, db=db, host="127.0.0.1", port=port, viewer=True,
                                 viewer_port=free_port(), workers=1)
    app = create_app(settings)
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, name="viewer-test-service", daemon=True)
    thread.start()
    wait_for(lambda: server.started or not thread.is_alive(), 60, "the service to start")
    assert server.started, "the service did not start"
    url = f"http://127.0.0.1:{port}"
    viewer = app.state.ctx.links.viewer
    assert viewer is not None, "the service started without its viewer"
    http = httpx.Client(base_url=url + "/api", timeout=30)
    try:
        yield Service(url, http, viewer)
    finally:
        http.close()
        server.should_exit = True
        thread.join(30)


@pytest.fixture(scope="session")
def browser() -> Iterator[Any]:
    """Headless Debian Chromium with software WebGL."""
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)")
    os.environ.setdefault("PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD", "1")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture(scope="session")
def pages(browser: Any) -> Pages:
    return Pages(browser)


@pytest.fixture
def tabs(pages: Pages, service: Service) -> Iterator[Tabs]:
    t = Tabs(pages, service.viewer)
    try:
        yield t
    finally:
        t.close()
