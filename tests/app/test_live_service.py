"""A real ``tilt serve`` (uvicorn on loopback, own database): solve, kill workers, kill the service.

Driven with httpx over real sockets, as a user's script would.
"""

from __future__ import annotations

import os
import signal

import httpx
import pytest

from service_support import LiveServer, create_board, process_gone, submit, tiny_doc, wait_job, wait_progress
from tiltcore import formats
from tiltcore.sim import verify

#: The tests share one service (``live``), except those that kill or stop theirs (several seconds each, more under load).
pytestmark = pytest.mark.slow


def test_create_solve_poll_fetch_and_verify(live):
    with live.client() as c:
        assert c.get("/api/health").json()["status"] == "ok"
        bid = create_board(c, tiny_doc())
        job = wait_job(c, submit(c, bid, planner="bfs", timeout_s=10)["id"])
        assert job["status"] == "solved"
        sol = c.get(f"/api/jobs/{job['id']}/solution").json()
        inst = formats.from_data(c.get(f"/api/boards/{bid}", params={"format": "reference"}).json()["instance"])
        assert sol["verified"] and verify(inst, sol["moves"])
        assert c.get(f"/api/jobs/{job['id']}/frames").json()["frames"][-1]["assembled"]
        assert c.get("/docs").status_code == 200


def test_a_body_over_the_limit_is_refused_over_the_wire(live):
    with live.client() as c:
        r = c.post("/api/boards", content=b" " * (5 * 2**20), headers={"content-type": "application/json"})
        assert r.status_code == 413 and r.json()["field"] == "body"
        assert c.get("/api/health").status_code == 200


def test_a_worker_killed_mid_job_fails_it_and_the_service_stays_healthy(live, long_doc):
    with live.client() as c:
        bid = create_board(c, long_doc)
        job = wait_progress(c, submit(c, bid, planner="bfs", timeout_s=120)["id"])
        os.kill(job["worker_pid"], signal.SIGKILL)
        ended = wait_job(c, job["id"])
        assert ended["status"] == "failed" and "killed" in ended["reason"]
        health = c.get("/api/health").json()
        assert health["status"] == "ok" and health["executor"]["ready"]
        small = create_board(c, tiny_doc())
        assert wait_job(c, submit(c, small, planner="bfs")["id"])["status"] == "solved"


def test_service_killed_mid_job_keeps_its_data_and_reruns_the_job_once(tmp_path, long_doc):
    server = LiveServer(tmp_path / "tilt.db", tmp_path / "serve.log").start()
    try:
        with server.client() as c:
            small = create_board(c, tiny_doc())
            done = wait_job(c, submit(c, small, planner="bfs")["id"])
            big = create_board(c, long_doc)
            job = wait_progress(c, submit(c, big, planner="bfs", timeout_s=300)["id"])
        server.kill()
        assert process_gone(job["worker_pid"]), "the job's process outlived the service"

        server.start()
        with server.client() as c:
            assert c.get(f"/api/boards/{small}").json()["tiles"] == 2
            assert c.get(f"/api/boards/{big}").status_code == 200
            again = c.get(f"/api/jobs/{done['id']}").json()
            assert again["status"] == "solved" and again["result"] == done["result"]
            assert c.get(f"/api/jobs/{done['id']}/solution").json()["moves"] == "W"
            rerun = wait_progress(c, job["id"])
            assert rerun["attempts"] == 2 and rerun["worker_pid"] != job["worker_pid"]
        server.kill()

        server.start()
        with server.client() as c:
            final = c.get(f"/api/jobs/{job['id']}").json()
            assert final["status"] == "failed" and final["reason"] == "interrupted"
            assert c.get("/api/health").json()["jobs"]["running"] == 0
    finally:
        server.stop()


def test_a_clean_stop_puts_running_jobs_back_without_using_an_attempt(tmp_path, long_doc):
    server = LiveServer(tmp_path / "tilt.db", tmp_path / "serve.log").start()
    try:
        with server.client() as c:
            big = create_board(c, long_doc)
            job = wait_progress(c, submit(c, big, planner="bfs", timeout_s=300)["id"])
        server.stop()
        assert process_gone(job["worker_pid"])
        server.start()
        with server.client() as c:
            rerun = wait_progress(c, job["id"])
            assert rerun["attempts"] == 1
            assert c.post(f"/api/jobs/{job['id']}/cancel").json()["status"] == "cancelled"
    finally:
        server.stop()


def test_unknown_paths_answer_json_404(live):
    r = httpx.get(f"{live.url}/api/nothing-here")
    assert r.status_code == 404 and r.json()["field"] == "path"
