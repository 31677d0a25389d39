"""Helpers of the service tests: settings on a temp database, an in-process
client, a real ``tilt serve`` on a free loopback port, and small instances.

(A module with its own name, so test modules import it unambiguously; the
fixtures are registered by conftest.py.)

Instances: ``tiny`` (two tiles, solved by one step W) is written here by
hand; ``long_instance`` is a 40x40 board with 9 tiles from bench/instances that
``bfs`` cannot finish within these tests, for jobs that must still be running.
"""

from __future__ import annotations

import atexit
import json
import os
import signal
import socket
import subprocess
import sys
import time
import warnings
from pathlib import Path
from typing import Any, Iterator

import httpx
import pytest

REPO = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
for _p in (str(REPO), str(HERE.parent)):  # the real `app` package, and the test planner plugin
    if _p not in sys.path:
        sys.path.append(_p)

warnings.filterwarnings("ignore", message=".*httpx.*", category=UserWarning)
from fastapi.testclient import TestClient  # noqa: E402

from app.main import create_app  # noqa: E402
from procs import owned, process_gone  # noqa: E402,F401
from app.settings import Settings  # noqa: E402
from tiltcore.runs import Launcher  # noqa: E402

INSTANCES = REPO / "bench" / "instances"
LONG = INSTANCES / "p1" / "cave_6_40_3_2_fixed_1.json"

RUNNING = ("queued", "running")
#: The plugin with planners that misbehave on purpose (tilt_test_planners.py).
PLUGIN = "tilt_test_planners"


def tiny_doc(name: str = "tiny") -> dict:
    """A 4x3 open board: tiles with glues a|b at (0,0) and (2,0); one step W assembles them."""
    return {
        "format": "tilt", "version": 1, "name": name,
        "board": {"width": 4, "height": 3, "rows": ["....", "....", "...."]},
        "glue_rules": {"pairs": [["a", "b"]], "reflexive": False},
        "tiles": [{"x": 0, "y": 0, "glues": [None, "a", None, None]},
                  {"x": 2, "y": 0, "glues": [None, None, None, "b"]}],
        "target": [[0, 0], [1, 0]],
    }


def seeded_doc() -> dict:
    """Like ``tiny_doc`` with the left tile a fixed seed."""
    doc = tiny_doc("seeded")
    doc["tiles"][0]["fixed"] = True
    return doc


@pytest.fixture(scope="session")
def long_doc() -> dict:
    return json.loads(LONG.read_text())


_launcher: Launcher | None = None


def shared_launcher() -> Launcher:
    """One warm run launcher per test process, shared by the apps of :func:`app_for`.

    Each app starting a launcher of its own cost a second of CPU, and each
    of its runs another second loading its planner's kernels; this one
    loads them once. Made on the main thread, which lives as long as the
    process (the launcher dies with the thread that started it).
    """
    global _launcher
    if _launcher is None or not _launcher.alive:
        _launcher = Launcher(preload=[PLUGIN]).start()
        atexit.register(_launcher.stop)
    return _launcher


def app_for(settings: Settings) -> Any:
    """The app for ``settings``, its local jobs forked from :func:`shared_launcher`."""
    return create_app(settings, launcher=shared_launcher())


def make_settings(db: Path, **overrides: Any) -> Settings:
    # job_warm off: an app that starts its own launcher (a Dask one, or without app_for) loads only what it runs
    values: dict[str, Any] = {"db": db, "viewer": False, "workers": 2, "job_grace": 1.0, "job_nice": 0,
                              "planner_modules": (PLUGIN,), "job_warm": False}
    values.update(overrides)
    return Settings.from_env({}, **values)


@pytest.fixture
def settings(tmp_path: Path) -> Settings:
    return make_settings(tmp_path / "tilt.db")


@pytest.fixture
def client(settings: Settings) -> Iterator[TestClient]:
    """A client of a fresh app (own database, own workers), lifespan included."""
    with TestClient(app_for(settings)) as c:
        yield c


@pytest.fixture(scope="module")
def shared_client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    """One app for a whole module of tests that do not disturb each other."""
    db = tmp_path_factory.mktemp("api") / "tilt.db"
    with TestClient(app_for(make_settings(db, max_side=64, max_tiles=50, max_body_bytes=200_000))) as c:
        yield c


def wait_job(client: Any, job_id: int, until: tuple[str, ...] | None = None, timeout: float = 90.0) -> dict:
    """Poll a job until its status is in ``until`` (default: any final status)."""
    end = time.monotonic() + timeout
    while True:
        job = client.get(f"/api/jobs/{job_id}").json()
        done = job["status"] in until if until else job["status"] not in RUNNING
        if done:
            return job
        if time.monotonic() > end:
            raise AssertionError(f"job {job_id} still {job['status']} after {timeout} s: {job}")
        time.sleep(0.05)


def wait_progress(client: Any, job_id: int, timeout: float = 90.0) -> dict:
    """Poll a job until it runs and has reported progress (with its worker pid)."""
    end = time.monotonic() + timeout
    while True:
        job = client.get(f"/api/jobs/{job_id}").json()
        if job["status"] == "running" and job["progress"] and job["worker_pid"]:
            return job
        if job["status"] not in RUNNING:
            raise AssertionError(f"job {job_id} ended before it could be watched: {job}")
        if time.monotonic() > end:
            raise AssertionError(f"job {job_id} never reported progress: {job}")
        time.sleep(0.05)


def create_board(client: Any, doc: dict) -> int:
    r = client.post("/api/boards", json=doc)
    assert r.status_code == 201, r.text
    return r.json()["id"]


def submit(client: Any, board_id: int, **body: Any) -> dict:
    r = client.post("/api/jobs", json={"board_id": board_id, **body})
    assert r.status_code == 202, r.text
    return r.json()


# -- a real service on loopback ---------------------------------------------------------


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class LiveServer:
    """``tilt serve`` in a child process on a free port with its own database."""

    def __init__(self, db: Path, log: Path, workers: int = 2):
        self.db = db
        self.log = log
        self.workers = workers
        self.proc: subprocess.Popen | None = None
        self.port = 0

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self, timeout: float = 90.0) -> "LiveServer":
        self.port = free_port()
        path = os.pathsep.join([str(HERE.parent), str(REPO), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)
        env = dict(os.environ, TILT_DB=str(self.db), TILT_VIEWER="0", TILT_WORKERS=str(self.workers),
                   TILT_HOST="127.0.0.1", TILT_PORT=str(self.port), TILT_JOB_GRACE="1",
                   TILT_PLANNER_MODULES=PLUGIN, PYTHONPATH=path)
        out = open(self.log, "ab")
        self.proc = subprocess.Popen([sys.executable, "-m", "tiltcore.cli", "serve"], env=env, cwd=REPO,
                                     stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, preexec_fn=owned)
        out.close()
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.proc.poll() is not None:
                raise AssertionError(f"the service exited with {self.proc.returncode}:\n{self.log.read_text()[-3000:]}")
            try:
                h = httpx.get(f"{self.url}/api/health", timeout=2)
                if h.status_code == 200 and h.json()["executor"]["ready"]:
                    return self
            except httpx.HTTPError:
                pass
            time.sleep(0.1)
        raise AssertionError(f"the service did not come up:\n{self.log.read_text()[-3000:]}")

    def client(self) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=30)

    def kill(self) -> None:
        """SIGKILL: no shutdown code runs."""
        assert self.proc is not None
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(30)

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """One ``tilt serve`` for the tests of a module that leave it as they found it (healthy, its workers ready)."""
    d = tmp_path_factory.mktemp("live")
    server = LiveServer(d / "tilt.db", d / "serve.log")
    try:
        yield server.start()
    finally:
        server.stop()
