"""The published contract holds: schemathesis, driven by /openapi.json, against the app served by uvicorn.

Every operation, the viewer's pages included, gets a bounded number of generated requests (valid and
invalid ones, plus schemathesis' coverage cases: boundaries, missing
parameters, unexpected methods). A server error, an answer outside the
documented status codes, headers or schemas, invalid data accepted, or an
``Allow`` header that disagrees with the document fails the test. Checks
about authentication are left out (the app here has no tokens; tests/app/
test_auth.py covers them). ``positive_data_acceptance`` also accepts 422:
the schema cannot say everything the service checks (that tiles stand on
open cells, that a planner suits the board), and such refusals are 422.
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
import threading
import time
from pathlib import Path
from typing import Iterator

import pytest

schemathesis = pytest.importorskip("schemathesis")
import httpx  # noqa: E402
import uvicorn  # noqa: E402
from hypothesis import HealthCheck, settings  # noqa: E402
from schemathesis.specs.openapi.checks import ignored_auth  # noqa: E402

from app.main import create_app  # noqa: E402
from service_support import free_port, make_settings, tiny_doc  # noqa: E402

#: Generated requests per operation and phase (about 20 operations).
EXAMPLES = 60


_DIR = Path(tempfile.mkdtemp(prefix="tilt-contract-"))
# the viewer runs too: its page routes are part of the document and are fuzzed with the rest
APP = create_app(make_settings(_DIR / "tilt.db", max_side=64, max_tiles=50, max_moves=500, max_timeout=30,
                               create_rate=0, max_active_jobs=0, viewer=True, viewer_port=free_port()))
# a body past the size limit is refused with 413 before it is read, whatever else is wrong with it
CONFIG = schemathesis.Config.from_dict({
    "checks": {"positive_data_acceptance": {"expected-statuses": ["2xx", "3xx", "401", "403", "404", "409", "422",
                                                                  "429"]},
               "negative_data_rejection": {"expected-statuses": ["400", "401", "403", "404", "405", "406", "409",
                                                                 "413", "415", "422", "428", "429"]}},
})


class _Uvicorn(threading.Thread):
    """The app served by uvicorn on a free loopback port, in a thread of this process."""

    def __init__(self) -> None:
        super().__init__(name="contract-uvicorn", daemon=True)
        self.port = free_port()
        self.server = uvicorn.Server(uvicorn.Config(APP, host="127.0.0.1", port=self.port, log_level="warning",
                                                    lifespan="on"))

    def run(self) -> None:
        self.server.run()

    def __enter__(self) -> "_Uvicorn":
        self.start()
        end = time.monotonic() + 60
        while not self.server.started:
            if not self.is_alive() or time.monotonic() > end:
                pytest.fail("uvicorn did not start")
            time.sleep(0.05)
        return self

    def __exit__(self, *exc: object) -> None:
        self.server.should_exit = True
        self.join(30)


SERVER = _Uvicorn().__enter__()


@atexit.register
def _stop() -> None:
    """Stop the server and remove its folder; at exit too, since every process that collects this
    module starts the server and not every one runs a test of it."""
    SERVER.__exit__()
    shutil.rmtree(_DIR, ignore_errors=True)


URL = f"http://127.0.0.1:{SERVER.port}"
schema = schemathesis.openapi.from_url(f"{URL}/openapi.json", config=CONFIG)


@pytest.fixture(scope="module", autouse=True)
def running_service() -> Iterator[None]:
    """A board and a job to find while the module runs; the server stops after it."""
    try:
        bid = httpx.post(f"{URL}/api/boards", json=tiny_doc()).json()["id"]
        httpx.post(f"{URL}/api/jobs", json={"board_id": bid, "planner": "bfs", "timeout_s": 5})
        yield
    finally:
        _stop()


@schema.parametrize()
@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck))
def test_contract(case: object) -> None:
    case.call_and_validate(excluded_checks=[ignored_auth])  # type: ignore[attr-defined]


def test_allow_lists_every_method_of_the_path() -> None:
    r = httpx.options(f"{URL}/api/boards/1")
    assert r.status_code == 204 and r.headers["allow"] == "GET, DELETE, OPTIONS"
    r = httpx.put(f"{URL}/api/boards/1", json={})
    assert r.status_code == 405 and r.headers["allow"] == "GET, DELETE, OPTIONS"
    assert r.json()["field"] == "method" and "allowed: GET, DELETE, OPTIONS" in r.json()["problem"]
    assert httpx.delete(f"{URL}/api/jobs").headers["allow"] == "GET, POST, OPTIONS"


def test_the_viewer_pages_are_in_the_document_and_take_ids_alone() -> None:
    paths = httpx.get(f"{URL}/openapi.json").json()["paths"]
    assert {"/viewer/board/{board_id}", "/viewer/job/{job_id}"} <= set(paths)
    r = httpx.get(f"{URL}/viewer/job/%C2%B6%1F%C3%B7%0E%F1%8C%BB%9B%5CH")  # once a 500: a backslash in the title
    assert r.status_code == 422 and r.json()["field"] == "job_id", r.text
    assert httpx.get(f"{URL}/viewer/board/1").status_code == 200


def test_numbers_the_store_cannot_hold_are_422() -> None:
    for path in ("/api/boards/9223372036854775808", "/api/jobs/0", "/api/boards?offset=9223372036854775808",
                 "/api/jobs?board_id=99999999999999999999", "/api/jobs/1/frames?offset=-1"):
        r = httpx.get(URL + path)
        assert r.status_code == 422, (path, r.text)
        assert r.json()["field"] in ("board_id", "job_id", "offset"), r.json()
    r = httpx.post(f"{URL}/api/jobs", json={"board_id": 2**63})
    assert r.status_code == 422 and r.json()["field"] == "board_id"
