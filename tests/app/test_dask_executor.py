"""The service's jobs on a Dask cluster (TILT_DASK_SCHEDULER): solve, progress, cancel, stop, no scheduler.

One LocalCluster of two worker processes on loopback serves the module; each
test starts the service against it with a database of its own.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.jobs import create_executor
from app.jobs import dask as dask_jobs
from app.main import create_app
from app.store import Store
from service_support import (
    create_board, free_port, make_settings, process_gone, submit, tiny_doc, wait_job, wait_progress,
)
from tiltcore import formats, planners
from tiltcore.sim import verify

distributed = pytest.importorskip("distributed")


def dask_client(tmp_path: Path, address: str) -> TestClient:
    return TestClient(create_app(make_settings(tmp_path / "tilt.db", dask_scheduler=address)))


def wait_ready(client: TestClient, timeout: float = 60.0) -> dict:
    end = time.monotonic() + timeout
    while True:
        ex = client.get("/api/health").json()["executor"]
        if ex["ready"] or time.monotonic() > end:
            return ex
        time.sleep(0.1)


def test_the_scheduler_setting_picks_the_dask_executor(tmp_path, cluster):
    settings = make_settings(tmp_path / "t.db", dask_scheduler=cluster)
    store = Store(settings.db).open()
    try:
        ex = create_executor(settings, store)
        assert isinstance(ex, dask_jobs.DaskExecutor) and ex.address == cluster
        assert ex.stats() == {"kind": "dask", "workers": 0, "running": 0, "ready": False, "alive": False,
                              "scheduler": cluster, "connect_failures": 0, "last_error": None,
                              "job_max_mb": settings.job_max_mb}
    finally:
        store.close()


def test_a_job_runs_on_the_cluster_and_its_plan_checks_out(tmp_path, cluster):
    with dask_client(tmp_path, cluster) as c:
        ex = wait_ready(c)
        assert ex["kind"] == "dask" and ex["ready"] and ex["workers"] == 2 and ex["dask_workers"] == 2
        assert c.get("/api/health").status_code == 200
        bid = create_board(c, tiny_doc())
        job = wait_job(c, submit(c, bid, planner="ggd", timeout_s=20)["id"])
        assert job["status"] == "solved", job
        sol = c.get(f"/api/jobs/{job['id']}/solution").json()
        assert sol["verified"] is True and verify(formats.from_data(tiny_doc()), sol["moves"])


def test_progress_reaches_the_store_and_cancel_reaches_the_worker(tmp_path, cluster, long_doc):
    with dask_client(tmp_path, cluster) as c:
        bid = create_board(c, long_doc)
        job = wait_progress(c, submit(c, bid, planner="bfs", timeout_s=120)["id"])
        seconds = job["progress"]["elapsed"]  # the planner's own clock, reported with its progress
        assert job["progress"]["nodes"] > 0 and 0 < seconds <= 120
        assert job["worker_pid"] > 0
        r = c.post(f"/api/jobs/{job['id']}/cancel")
        # 200 once the job has ended within the route's wait, 202 while the worker is still stopping it
        assert (r.status_code, r.json()["status"]) in {(200, "cancelled"), (202, "running")}, r.text
        done = wait_job(c, job["id"])
        assert done["status"] == "cancelled", done
        assert process_gone(job["worker_pid"])  # the planner's process on the worker is gone
        history = c.get(f"/api/jobs/{job['id']}/progress").json()
        assert history, "no progress snapshots were kept"


def test_a_planner_deaf_to_its_stop_flag_is_killed_on_the_worker(tmp_path, cluster):
    with dask_client(tmp_path, cluster) as c:
        bid = create_board(c, tiny_doc())
        job = wait_progress(c, submit(c, bid, planner="test-sleep", timeout_s=120)["id"])
        c.post(f"/api/jobs/{job['id']}/cancel")
        assert wait_job(c, job["id"])["status"] == "cancelled"
        assert process_gone(job["worker_pid"])


def test_stopping_the_service_puts_running_jobs_back_in_the_queue(tmp_path, cluster, long_doc):
    db = tmp_path / "tilt.db"
    with TestClient(create_app(make_settings(db, dask_scheduler=cluster))) as c:
        bid = create_board(c, long_doc)
        job = wait_progress(c, submit(c, bid, planner="bfs", timeout_s=120)["id"])
    assert process_gone(job["worker_pid"])  # the cluster does not keep running it
    store = Store(db).open()
    try:
        row = store.get_job(job["id"])
        assert row["status"] == "queued" and row["attempts"] == 0, row
    finally:
        store.close()
    with TestClient(create_app(make_settings(db, dask_scheduler=cluster))) as c:  # and it runs again
        again = wait_progress(c, job["id"])
        assert again["attempts"] == 1
        c.post(f"/api/jobs/{job['id']}/cancel")
        assert wait_job(c, job["id"])["status"] == "cancelled"


def test_an_unreachable_scheduler_leaves_jobs_queued_and_health_degraded(tmp_path, monkeypatch):
    monkeypatch.setattr(dask_jobs, "CONNECT_TIMEOUT", 1.0)
    with dask_client(tmp_path, f"tcp://127.0.0.1:{free_port()}") as c:
        bid = create_board(c, tiny_doc())
        job = submit(c, bid, planner="ggd", timeout_s=10)
        end = time.monotonic() + 60
        while c.get("/api/health").status_code != 503 and time.monotonic() < end:
            time.sleep(0.1)
        h = c.get("/api/health")
        assert h.status_code == 503 and h.json()["status"] == "degraded"
        assert "scheduler" in h.json()["executor"]["last_error"]
        assert c.get(f"/api/jobs/{job['id']}").json()["status"] == "queued"


#: An instance whose first member does not answer in its share and whose second does (tests/test_work.py).
LATER = "p2_unseen/cave_15_80_5_1_notfixed_2.json"
LATER_NODES = 3_000_000


def test_an_auto_jobs_members_run_on_the_cluster_and_plan_as_one_worker(tmp_path, cluster, instances_dir):
    path = instances_dir / LATER
    options = {"shorten": False}
    local = planners.solve(formats.load(path), "auto", timeout=300, max_nodes=LATER_NODES,
                           options={**options, "workers": 1})
    assert [r["status"] for r in local.extra["tried"]] == ["budget", "solved"]
    db = tmp_path / "tilt.db"
    with TestClient(create_app(make_settings(db, dask_scheduler=cluster))) as c:
        wait_ready(c)
        bid = create_board(c, json.loads(path.read_text()))
        job = wait_job(c, submit(c, bid, planner="auto", timeout_s=300, max_nodes=LATER_NODES, options=options)["id"],
                       timeout=300)
        assert job["status"] == "solved" and job["result"]["capped"] is False, job
        moves = c.get(f"/api/jobs/{job['id']}/solution").json()["moves"]
    store = Store(db).open()
    try:
        result = store.get_job(job["id"])["result"]
    finally:
        store.close()
    assert result["extra"].get("dask") is True  # the members were tasks on the cluster
    assert [r["nodes"] for r in result["extra"]["tried"]] == [r["nodes"] for r in local.extra["tried"]]
    assert moves == local.moves


def test_cancelling_an_auto_job_stops_its_members_on_the_cluster(tmp_path, cluster, instances_dir):
    path = instances_dir / "p3" / "cave_25_80_10_1_notfixed_1.json"  # no member answers in seconds
    with dask_client(tmp_path, cluster) as c, distributed.Client(cluster) as watch:
        wait_ready(c)
        bid = create_board(c, json.loads(path.read_text()))
        job = wait_progress(c, submit(c, bid, planner="auto", timeout_s=120)["id"])
        end = time.monotonic() + 30
        while sum(len(keys) for keys in watch.processing().values()) < 2 and time.monotonic() < end:
            time.sleep(0.1)  # the job's task and at least one member's
        assert sum(len(keys) for keys in watch.processing().values()) >= 2
        c.post(f"/api/jobs/{job['id']}/cancel")
        assert wait_job(c, job["id"])["status"] == "cancelled"
        end = time.monotonic() + 30
        while any(watch.processing().values()) and time.monotonic() < end:
            time.sleep(0.2)
        assert not any(watch.processing().values()), watch.processing()
