"""Who may do what: tokens and roles on every route, the open door refused, tokens never logged."""

from __future__ import annotations

import logging
import os
import sqlite3
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import pytest
from fastapi.testclient import TestClient
from hypothesis import given, settings as hsettings, strategies as st

from app.auth import RedactTokens, TokenFileError, Tokens, load_tokens, parse_tokens
from app.main import create_app, open_door, serve
from app.settings import Settings
from app.store import MIGRATIONS, Store
from service_support import HERE, REPO, app_for, create_board, free_port, make_settings, owned, tiny_doc

READ = "read-token-0123456789"
WRITE = "write-token-0123456789"
ADMIN = "admin-token-0123456789"
TOKENS = f"""# who may use the service
alice  read   {READ}
bob    write  {WRITE}   # may create and cancel

carol  admin  {ADMIN}
"""


def bearer(token: str) -> dict:
    return {"Authorization": f"Bearer {token}"}


@pytest.fixture(scope="module")
def guarded(tmp_path_factory: pytest.TempPathFactory):
    """An app with the three tokens above."""
    d = tmp_path_factory.mktemp("auth")
    (d / "tokens").write_text(TOKENS)
    with TestClient(app_for(make_settings(d / "tilt.db", api_tokens=d / "tokens"))) as c:
        yield c


def _paths(client: TestClient) -> list[tuple[str, str]]:
    spec = client.get("/openapi.json").json()
    return [(m.upper(), p.replace("{board_id}", "1").replace("{job_id}", "1").replace("{name}", "bfs"))
            for p, ops in spec["paths"].items() for m in ops if p.startswith("/api")]


def test_every_api_route_but_health_needs_a_token(guarded: TestClient) -> None:
    routes = _paths(guarded)
    assert len(routes) >= 15
    for method, path in routes:
        r = guarded.request(method, path)
        if path == "/api/health":
            assert r.status_code == 200, r.text
            continue
        assert r.status_code == 401, (method, path, r.status_code, r.text)
        assert r.headers["www-authenticate"].startswith("Bearer")
        body = r.json()
        assert body["field"] == "authorization" and "Bearer" in body["problem"], body
    r = guarded.get("/api/boards", headers=bearer("not-a-known-token-at-all"))
    assert r.status_code == 401 and "not known" in r.json()["problem"]
    assert 'error="invalid_token"' in r.headers["www-authenticate"]
    assert guarded.get("/api/boards", headers={"Authorization": f"Basic {READ}"}).status_code == 401
    # unknown paths under /api tell nothing without a token either
    assert guarded.get("/api/nothing-here").status_code == 401


def test_roles_read_write_admin(guarded: TestClient) -> None:
    r = guarded.post("/api/boards", json=tiny_doc(), headers=bearer(READ))
    assert r.status_code == 403, r.text
    assert r.json()["field"] == "authorization" and "needs write" in r.json()["problem"]
    r = guarded.post("/api/boards", json=tiny_doc(), headers=bearer(WRITE))
    assert r.status_code == 201, r.text
    bid = r.json()["id"]
    assert guarded.get(f"/api/boards/{bid}", headers=bearer(READ)).status_code == 200
    assert guarded.get("/api/planners", headers=bearer(READ)).status_code == 200
    r = guarded.post(f"/api/boards/{bid}/simulate", json={"moves": "W"}, headers=bearer(READ))
    assert r.status_code == 200 and r.json()["assembled"], r.text
    assert guarded.post("/api/jobs", json={"board_id": bid, "planner": "bfs"}, headers=bearer(READ)).status_code == 403
    r = guarded.post("/api/jobs", json={"board_id": bid, "planner": "bfs", "timeout_s": 5}, headers=bearer(WRITE))
    assert r.status_code == 202, r.text
    job = r.json()
    assert job["token_name"] == "bob"
    assert guarded.get(f"/api/jobs/{job['id']}", headers=bearer(ADMIN)).json()["token_name"] == "bob"
    assert guarded.post(f"/api/jobs/{job['id']}/cancel", headers=bearer(READ)).status_code == 403
    assert guarded.post(f"/api/jobs/{job['id']}/cancel", headers=bearer(WRITE)).status_code in (200, 202, 409)
    # only admin deletes
    assert guarded.delete(f"/api/boards/{bid}", headers=bearer(READ)).status_code == 403
    assert guarded.delete(f"/api/boards/{bid}", headers=bearer(WRITE)).status_code == 403
    assert guarded.delete(f"/api/boards/{bid}", headers=bearer(ADMIN)).status_code == 204
    assert guarded.get(f"/api/boards/{bid}", headers=bearer(ADMIN)).status_code == 404


def test_pages_without_data_stay_open(guarded: TestClient) -> None:
    assert guarded.get("/").status_code == 200
    assert guarded.get("/openapi.json").status_code == 200
    spec = guarded.get("/openapi.json").json()
    assert spec["components"]["securitySchemes"]["bearer"]["scheme"] == "bearer"
    assert spec["paths"]["/api/boards"]["post"]["security"] == [{"bearer": []}]
    assert "security" not in spec["paths"]["/api/health"]["get"]


def test_viewer_pages_sign_in_with_a_cookie(guarded: TestClient) -> None:
    r = guarded.get("/viewer/board/1", follow_redirects=False)
    assert r.status_code == 401 and "token" in r.text and "<form" in r.text
    r = guarded.get("/viewer/board/1?token=wrong-token-wrong-token", follow_redirects=False)
    assert r.status_code == 401 and "not known" in r.text
    r = guarded.get(f"/viewer/board/1?token={READ}", follow_redirects=False)
    assert r.status_code == 303 and r.headers["location"] == "/viewer/board/1"
    cookie = r.headers["set-cookie"]
    assert "HttpOnly" in cookie and "SameSite=Strict" in cookie
    # with the cookie the gate lets the page through (the viewer is off in this app: 404, not 401)
    guarded.cookies.set("tilt_token", READ)
    try:
        assert guarded.get("/viewer/board/1").status_code != 401
        # the cookie is not a token for the API
        assert guarded.get("/api/boards").status_code == 401
    finally:
        guarded.cookies.clear()


def test_without_tokens_everything_is_as_before(client: TestClient) -> None:
    bid = create_board(client, tiny_doc())
    r = client.post("/api/jobs", json={"board_id": bid, "planner": "bfs", "timeout_s": 5})
    assert r.status_code == 202 and r.json()["token_name"] is None
    assert client.delete(f"/api/boards/{bid}").status_code == 204


# -- the tokens file ---------------------------------------------------------------------


def test_tokens_file_parsing() -> None:
    tokens = parse_tokens(TOKENS, "t")
    assert [(t.name, t.role) for t in tokens] == [("alice", "read"), ("bob", "write"), ("carol", "admin")]
    assert READ not in repr(tokens)
    for text, words in [
        ("alice read", "line 1: expected NAME ROLE TOKEN"),
        (f"\n\nalice boss {READ}", "line 3: role 'boss'"),
        ("alice read short", "at least 16"),
        (f"alice read {READ}\nalice write {WRITE}", "line 2: name 'alice' is already used on line 1"),
        (f"alice read {READ}\nbob write {READ}", "line 2: the token of 'bob' is the same"),
        ("# nothing\n", "no tokens"),
    ]:
        with pytest.raises(TokenFileError) as e:
            parse_tokens(text, "tokens.txt")
        assert "tokens.txt" in str(e.value) and words in str(e.value), (text, str(e.value))
    with pytest.raises(TokenFileError, match="cannot read"):
        load_tokens("/nonexistent/tokens")


def test_a_bad_tokens_file_stops_the_service(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                             capsys: pytest.CaptureFixture) -> None:
    bad = tmp_path / "tokens"
    bad.write_text(f"alice read {READ}\nbob writer {WRITE}\n")
    monkeypatch.setenv("TILT_API_TOKENS", str(bad))
    monkeypatch.setenv("TILT_DB", str(tmp_path / "tilt.db"))
    assert serve() == 2
    err = capsys.readouterr().err
    assert f"{bad}, line 2: role 'writer'" in err and err.count("\n") == 1


# -- no open door --------------------------------------------------------------------------


def test_open_door_rule() -> None:
    s = Settings.from_env({})
    assert open_door(s) is None
    for host in ("127.0.0.1", "127.0.0.2", "localhost", "::1"):
        assert open_door(Settings.from_env({"TILT_HOST": host})) is None, host
    why = open_door(Settings.from_env({"TILT_HOST": "0.0.0.0"}))
    assert why and "TILT_API_TOKENS" in why and "TILT_ALLOW_OPEN=1" in why
    assert open_door(Settings.from_env({"TILT_HOST": "0.0.0.0", "TILT_ALLOW_OPEN": "1"})) is None
    assert open_door(Settings.from_env({"TILT_HOST": "10.1.2.3", "TILT_API_TOKENS": "/x"})) is None


def _serve(tmp_path: Path, **env: str) -> subprocess.Popen:
    path = os.pathsep.join([str(HERE), str(REPO), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    # no job runs on these: without warm-up, the run launcher is never started
    full = dict(os.environ, TILT_DB=str(tmp_path / "tilt.db"), TILT_VIEWER="0", TILT_WORKERS="1", TILT_JOB_WARM="0",
                PYTHONPATH=path, **env)
    for key in ("TILT_API_TOKENS", "TILT_ALLOW_OPEN"):
        if key not in env:
            full.pop(key, None)
    return subprocess.Popen([sys.executable, "-m", "tiltcore.cli", "serve"], env=full, cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True,
                            preexec_fn=owned)


def test_tilt_serve_refuses_an_open_door(tmp_path: Path) -> None:
    proc = _serve(tmp_path, TILT_HOST="0.0.0.0", TILT_PORT=str(free_port()))
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "TILT_API_TOKENS" in lines[0] and "TILT_ALLOW_OPEN=1" in lines[0], err


def _wait_up(proc: subprocess.Popen, url: str, seconds: float = 120.0) -> None:
    """Wait until the ``tilt serve`` in ``proc`` answers its health route at ``url``."""
    end = time.monotonic() + seconds
    while True:
        assert proc.poll() is None, proc.communicate()
        try:
            if httpx.get(f"{url}/api/health", timeout=2).status_code in (200, 503):
                return
        except httpx.HTTPError:
            pass
        if time.monotonic() > end:
            pytest.fail("tilt serve did not come up")
        time.sleep(0.2)


@pytest.mark.slow
def test_tilt_serve_opens_when_told_to(tmp_path: Path) -> None:
    port = free_port()
    proc = _serve(tmp_path, TILT_HOST="0.0.0.0", TILT_PORT=str(port), TILT_ALLOW_OPEN="1")
    try:
        _wait_up(proc, f"http://127.0.0.1:{port}")
    finally:
        proc.terminate()
        proc.communicate(timeout=60)


# -- tokens never in logs --------------------------------------------------------------------


def test_tokens_never_reach_the_logs(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    (tmp_path / "tokens").write_text(TOKENS)
    caplog.set_level(logging.DEBUG)
    with TestClient(app_for(make_settings(tmp_path / "tilt.db", api_tokens=tmp_path / "tokens"))) as c:
        bid = c.post("/api/boards", json=tiny_doc(), headers=bearer(WRITE)).json()["id"]
        c.post("/api/boards", json=tiny_doc(), headers=bearer(READ))
        c.get("/api/boards", headers=bearer("an-unknown-token-123"))
        c.get(f"/viewer/board/{bid}?token={ADMIN}", follow_redirects=False)
        c.get(f"/api/boards/{bid}", headers=bearer(ADMIN))
        c.get("/api/boards/99999999999999999999999", headers=bearer(ADMIN))
    # (httpx's own lines are the test client's, not the service's)
    text = "\n".join(r.getMessage() for r in caplog.records if not r.name.startswith(("httpx", "httpcore")))
    for secret in (READ, WRITE, ADMIN, "an-unknown-token-123"):
        assert secret not in text
    # the access log line of a sign-in link, as uvicorn writes it
    record = logging.LogRecord("uvicorn.access", logging.INFO, __file__, 1, '%s - "%s %s HTTP/%s" %d',
                               ("127.0.0.1:5", "GET", f"/viewer/board/1?token={ADMIN}&x=1", "1.1", 303), None)
    RedactTokens().filter(record)
    assert ADMIN not in record.getMessage() and "token=***&x=1" in record.getMessage()


@pytest.mark.slow
def test_access_log_of_a_live_service_has_no_tokens(tmp_path: Path) -> None:
    (tmp_path / "tokens").write_text(TOKENS)
    port = free_port()
    proc = _serve(tmp_path, TILT_HOST="127.0.0.1", TILT_PORT=str(port), TILT_API_TOKENS=str(tmp_path / "tokens"),
                  TILT_ACCESS_LOG="1")
    url = f"http://127.0.0.1:{port}"
    try:
        _wait_up(proc, url)
        assert httpx.get(f"{url}/api/boards", headers=bearer(READ)).status_code == 200
        assert httpx.get(f"{url}/api/boards").status_code == 401
        assert httpx.get(f"{url}/viewer?token={ADMIN}").status_code in (303, 200, 404, 503)
    finally:
        proc.terminate()
        out, err = proc.communicate(timeout=60)
    log = out + err
    assert "GET /api/boards" in log and "token=***" in log, log[-2000:]
    for secret in (READ, WRITE, ADMIN):
        assert secret not in log


# -- an old database keeps working ----------------------------------------------------------


def test_a_schema_1_database_migrates(tmp_path: Path) -> None:
    db = tmp_path / "old.db"
    conn = sqlite3.connect(db)
    conn.executescript(MIGRATIONS[0] + "; PRAGMA user_version = 1;")
    conn.execute("INSERT INTO boards (created, name, width, height, tiles, target_size, has_seed, source, instance)"
                 " VALUES (0, 'b', 1, 1, 0, 0, 0, 'upload', '{}')")
    conn.execute("INSERT INTO jobs (board_id, planner, timeout_s, options, status, created)"
                 " VALUES (1, 'bfs', 5, '{}', 'solved', 0)")
    conn.commit()
    conn.close()
    store = Store(db).open()
    try:
        job = store.get_job(1)
        assert job is not None and job["token_name"] is None and job["status"] == "solved"
        assert store.conn().execute("PRAGMA user_version").fetchone()[0] == len(MIGRATIONS)
    finally:
        store.close()


# -- one port for the browser: the scene websocket through the API's port ----------------------


@contextmanager
def guarded_viewer_service(tmp_path: Path) -> Iterator[tuple[int, object]]:
    """A live service with tokens and the viewer, in a thread on loopback: ``(port, viewer)``."""
    import threading

    import uvicorn

    (tmp_path / "tokens").write_text(TOKENS)
    port = free_port()
    settings = Settings.from_env({}, db=tmp_path / "tilt.db", host="127.0.0.1", port=port, viewer=True,
                                 viewer_port=free_port(), workers=1, api_tokens=tmp_path / "tokens")
    app = create_app(settings)
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        end = time.monotonic() + 60
        while not server.started:
            if not thread.is_alive() or time.monotonic() > end:
                pytest.fail("the service did not start")
            time.sleep(0.05)
        yield port, app.state.ctx.links.viewer
    finally:
        server.should_exit = True
        thread.join(30)


def test_the_scene_websocket_comes_through_the_api_port_with_a_token(tmp_path: Path) -> None:
    """With tokens, /viewer/ws refuses a browser without the cookie and passes the scene on with it."""
    pytest.importorskip("viser")
    import asyncio

    import viser
    from websockets.asyncio.client import connect
    from websockets.exceptions import InvalidStatus

    from app.viewer import page

    with guarded_viewer_service(tmp_path) as (port, viewer):
        assert viewer is not None and viewer.port is not None
        # the scene server itself listens on loopback only
        assert viewer.server.get_host() in ("127.0.0.1", "localhost")
        url = f"ws://127.0.0.1:{port}/viewer/ws"
        proto = [f"viser-v{viser.__version__}"]

        async def refused() -> int:
            try:
                async with connect(url, subprotocols=proto):
                    return 0
            except InvalidStatus as e:
                return e.response.status_code

        async def through(cookie: str) -> tuple[str | None, bytes | str, list]:
            async with connect(url, subprotocols=proto, additional_headers={"Cookie": f"tilt_token={cookie}"},
                               max_size=None) as ws:
                first = await asyncio.wait_for(ws.recv(), 30)
                seen = [v[0].role for v in page._callers.values() if v[0] is not None]
                return ws.subprotocol, first, seen

        assert asyncio.run(refused()) == 403
        sub, first, roles = asyncio.run(through(READ))
        assert sub == proto[0] and first  # the scene server's first message came back through the API port
        assert roles == ["read"]
        page_ok = httpx.get(f"http://127.0.0.1:{port}/viewer/board/1", cookies={"tilt_token": READ})
        assert page_ok.status_code == 200 and "/viewer/ws" in page_ok.text


@given(st.text(min_size=0, max_size=40))
@hsettings(max_examples=300, deadline=None)
def test_only_the_exact_secret_matches(guess: str) -> None:
    tokens = Tokens(parse_tokens(TOKENS))
    found = tokens.match(guess)
    expected = {READ: "alice", WRITE: "bob", ADMIN: "carol"}.get(guess)
    assert (found.name if found else None) == expected
    for secret, name in ((READ, "alice"), (WRITE, "bob"), (ADMIN, "carol")):
        assert tokens.match(secret).name == name  # type: ignore[union-attr]
        assert tokens.match(secret + guess[:1] if guess else secret[:-1]) is None


def test_health_says_whether_tokens_are_needed(guarded: TestClient, client: TestClient) -> None:
    assert guarded.get("/api/health").json()["auth"] == "tokens"
    assert client.get("/api/health").json()["auth"] == "none"
    assert client.get("/api/health").json()["limits"]["max_active_jobs"] == 100


def test_a_viewer_tab_acts_with_its_browsers_token() -> None:
    """The scene connection's port says whose tab it is: its API calls carry that token, and read cannot solve."""
    pytest.importorskip("viser")
    from types import SimpleNamespace

    from app.auth import Caller
    from app.viewer import Viewer, page

    viewer = Viewer("http://127.0.0.1:1", "127.0.0.1", 0, token="viewer-own-token-0123456789")
    conns = {1: SimpleNamespace(remote_address=("127.0.0.1", 40001)),
             2: SimpleNamespace(remote_address=("127.0.0.1", 40002)),
             3: SimpleNamespace(remote_address=("127.0.0.1", 40003))}
    viewer.server = SimpleNamespace(_websock_server=SimpleNamespace(_live_connections=conns))  # type: ignore[assignment]
    with page._callers_lock:
        page._callers[40001] = (Caller("alice", "read", "10.0.0.1"), READ)
        page._callers[40002] = (Caller("bob", "write", "10.0.0.2"), WRITE)
    try:
        reader, may = viewer.session_for(SimpleNamespace(client_id=1))  # type: ignore[arg-type]
        assert not may and reader.api.client.http.headers["authorization"] == f"Bearer {READ}"
        writer, may = viewer.session_for(SimpleNamespace(client_id=2))  # type: ignore[arg-type]
        assert may and writer.api.client.http.headers["authorization"] == f"Bearer {WRITE}"
        direct, may = viewer.session_for(SimpleNamespace(client_id=3))  # type: ignore[arg-type]
        assert not may and direct.api is viewer.api  # not through /viewer/ws: the viewer's own read token
        open_viewer = Viewer("http://127.0.0.1:1", "127.0.0.1", 0)
        open_viewer.server = viewer.server
        assert open_viewer.session_for(SimpleNamespace(client_id=3))[1]  # type: ignore[arg-type]  # no tokens
        for api in (reader.api, writer.api, viewer.api, open_viewer.api):
            api.close()
    finally:
        with page._callers_lock:
            page._callers.pop(40001, None)
            page._callers.pop(40002, None)
        viewer.server = None


@pytest.mark.browser
@pytest.mark.slow
def test_viewer_in_chromium_needs_the_cookie_and_acts_with_its_token(tmp_path: Path) -> None:
    """Real Chromium: no page and no scene without signing in; signed in, the tab acts with the browser's token."""
    chromium = Path("/usr/bin/chromium")
    if not chromium.exists():
        pytest.skip(f"{chromium} is missing (apt-get install chromium)")
    os.environ.setdefault("PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD", "1")
    from playwright.sync_api import sync_playwright

    with guarded_viewer_service(tmp_path) as (port, viewer):
        url = f"http://127.0.0.1:{port}"
        bid = httpx.post(f"{url}/api/boards", json=tiny_doc(), headers=bearer(WRITE)).json()["id"]

        def session_after(known: set) -> object:
            end = time.monotonic() + 60
            while time.monotonic() < end:
                fresh = [s for cid, s in list(viewer.sessions.items()) if cid not in known and s.ready.is_set()]
                if fresh:
                    return fresh[0]
                time.sleep(0.05)
            raise AssertionError("no viewer session")

        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(chromium), headless=True,
                                         args=["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox",
                                               "--disable-gpu-rasterization", "--disable-gpu-compositing"])
            try:
                stranger = browser.new_context()
                page = stranger.new_page()
                r = page.goto(f"{url}/viewer/board/{bid}")
                assert r is not None and r.status == 401 and page.locator("input[name=token]").count() == 1
                assert not viewer.sessions  # no scene either
                for token, may in ((READ, False), (WRITE, True)):
                    ctx = browser.new_context()
                    page = ctx.new_page()
                    known = set(viewer.sessions)
                    r = page.goto(f"{url}/viewer/board/{bid}?token={token}")
                    assert r is not None and r.status == 200 and token not in page.url
                    s = session_after(known)
                    assert s.error is None and s.board_id == str(bid)
                    assert s.api.client.http.headers["authorization"] == f"Bearer {token}"
                    assert s.solve_button.disabled is (not may)
                    ctx.close()
            finally:
                browser.close()
