"""Solve jobs through the API: solve and verify, cancel, timeouts, crashes, memory, queue, events."""

from __future__ import annotations

import json
import os
import signal

import pytest
from fastapi.testclient import TestClient

from service_support import (app_for, create_board, make_settings, process_gone, seeded_doc, submit, tiny_doc,
                             wait_job, wait_progress)
from tiltcore import formats
from tiltcore.sim import verify


def test_solve_poll_fetch_and_verify_the_plan(client):
    bid = create_board(client, tiny_doc())
    r = client.post("/api/jobs", json={"board_id": bid, "planner": "bfs", "timeout_s": 10})
    assert r.status_code == 202
    assert r.headers["location"] == f"/api/jobs/{r.json()['id']}"
    job = wait_job(client, r.json()["id"])
    assert job["status"] == "solved", job
    assert job["result"]["verified"] is True and job["result"]["length"] == 1
    assert job["attempts"] == 1 and job["finished"] >= job["started"] >= job["created"]
    sol = client.get(f"/api/jobs/{job['id']}/solution").json()
    assert sol["moves"] == "W" and sol["length"] == 1 and sol["verified"] is True
    instance = formats.from_data(client.get(f"/api/boards/{bid}").json()["instance"])
    assert verify(instance, sol["moves"])
    frames = client.get(f"/api/jobs/{job['id']}/frames").json()
    assert frames["total"] == len(frames["frames"]) == 2
    assert frames["frames"][-1]["assembled"] is True and frames["frames"][0]["assembled"] is False


def test_a_job_result_says_no_plan_is_shorter_than_an_optimal_one(client):
    bid = create_board(client, tiny_doc())
    job = wait_job(client, submit(client, bid, planner="bfs", timeout_s=10)["id"])
    assert job["status"] == "solved" and job["result"]["lower_bound"] == job["result"]["length"] == 1


def test_an_improving_job_keeps_each_shorter_plan_in_its_progress(client, instances_dir):
    # mmpt's plan is more than twice the optimum (49), which gd proves in well under a second
    doc = json.loads((instances_dir / "p1" / "cave_3_40_1_2_notfixed_1.json").read_text())
    bid = create_board(client, doc)
    job = wait_job(client, submit(client, bid, planner="auto", timeout_s=10, options={"improve": True})["id"])
    assert job["status"] == "solved", job
    snaps = client.get(f"/api/jobs/{job['id']}/progress").json()["snapshots"]
    lengths = [s["length"] for s in snaps if s["phase"] == "improve"]
    assert len(lengths) >= 2 and all(a > b for a, b in zip(lengths, lengths[1:]))
    assert lengths[-1] == job["result"]["length"] == job["result"]["lower_bound"] == 49


def test_default_planner_is_used_when_none_is_named(client):
    bid = create_board(client, tiny_doc())
    job = submit(client, bid)
    default = client.get("/api/planners").json()["default"]
    assert job["planner"] == default
    assert wait_job(client, job["id"])["status"] == "solved"


def test_planners_say_which_take_workers(client):
    parallel = {p["name"]: p["parallel"] for p in client.get("/api/planners").json()["planners"]}
    assert {name for name, yes in parallel.items() if yes} == {"auto", "mmp", "mmpt", "dfp"}


def test_solve_from_a_given_configuration(client):
    """``tiles`` in the job: the viewer's "solve from here"."""
    bid = create_board(client, tiny_doc())
    start = [[0, 0], [3, 2]]
    job = wait_job(client, submit(client, bid, planner="bfs", timeout_s=10, tiles=start)["id"])
    assert job["status"] == "solved" and job["tiles"] == start
    sol = client.get(f"/api/jobs/{job['id']}/solution").json()
    assert sol["tiles"] == start and sol["length"] > 1
    instance = formats.from_data(tiny_doc()).with_positions([tuple(c) for c in start])
    assert verify(instance, sol["moves"])
    frames = client.get(f"/api/jobs/{job['id']}/frames").json()["frames"]
    assert frames[0]["tiles"] == start and frames[-1]["assembled"]


def test_frames_come_in_pages(client):
    bid = create_board(client, tiny_doc())
    job = wait_job(client, submit(client, bid, planner="bfs", timeout_s=10, tiles=[[0, 0], [3, 2]])["id"])
    whole = client.get(f"/api/jobs/{job['id']}/frames").json()
    page = client.get(f"/api/jobs/{job['id']}/frames", params={"offset": 1, "limit": 2}).json()
    assert page["total"] == whole["total"] and page["offset"] == 1
    assert page["frames"] == whole["frames"][1:3]


def test_cancel_stops_a_running_job(client, long_doc):
    bid = create_board(client, long_doc)
    job = wait_progress(client, submit(client, bid, planner="bfs", timeout_s=120)["id"])
    seconds = job["progress"]["elapsed"]  # the planner's own clock, reported with its progress
    assert job["progress"]["nodes"] > 0 and 0 < seconds <= 120
    r = client.post(f"/api/jobs/{job['id']}/cancel")
    assert r.status_code == 200, r.text
    assert r.json()["status"] == "cancelled"
    assert process_gone(job["worker_pid"])
    assert client.get(f"/api/jobs/{job['id']}/solution").status_code == 409
    assert client.post(f"/api/jobs/{job['id']}/cancel").status_code == 200  # cancelling twice is harmless


def test_cancel_kills_a_planner_that_ignores_its_stop_flag(client):
    bid = create_board(client, tiny_doc())
    job = wait_progress(client, submit(client, bid, planner="test-sleep", timeout_s=120)["id"])
    r = client.post(f"/api/jobs/{job['id']}/cancel")
    assert r.status_code == 200 and r.json()["status"] == "cancelled"
    assert process_gone(job["worker_pid"])


def test_cancel_of_a_queued_job_takes_it_off_the_queue(tmp_path, long_doc):
    with TestClient(app_for(make_settings(tmp_path / "t.db", workers=1))) as c:
        bid = create_board(c, long_doc)
        first = wait_progress(c, submit(c, bid, planner="bfs", timeout_s=120)["id"])
        second = submit(c, bid, planner="bfs", timeout_s=120)
        assert c.get(f"/api/jobs/{second['id']}").json()["queue_position"] == 1
        r = c.post(f"/api/jobs/{second['id']}/cancel")
        assert r.status_code == 200 and r.json()["status"] == "cancelled" and r.json()["attempts"] == 0
        assert c.post(f"/api/jobs/{first['id']}/cancel").json()["status"] == "cancelled"


def test_a_finished_job_cannot_be_cancelled(client):
    bid = create_board(client, tiny_doc())
    job = wait_job(client, submit(client, bid, planner="bfs")["id"])
    r = client.post(f"/api/jobs/{job['id']}/cancel")
    assert r.status_code == 409 and r.json()["field"] == "status" and "solved" in r.json()["problem"]


def test_a_job_that_times_out(client, long_doc):
    bid = create_board(client, long_doc)
    job = wait_job(client, submit(client, bid, planner="bfs", timeout_s=1)["id"])
    assert job["status"] == "timeout", job
    assert job["result"]["status"] == "timeout" and job["result"]["length"] == 0
    r = client.get(f"/api/jobs/{job['id']}/solution")
    assert r.status_code == 409 and "timeout" in r.json()["problem"]


def test_a_planner_that_overruns_its_deadline_is_killed(client):
    bid = create_board(client, tiny_doc())
    job = wait_job(client, submit(client, bid, planner="test-sleep", timeout_s=0.5)["id"])
    assert job["status"] == "timeout" and "killed at the deadline" in job["reason"]


def test_a_crashing_worker_fails_the_job_with_a_reason(client):
    bid = create_board(client, tiny_doc())
    job = wait_job(client, submit(client, bid, planner="test-crash")["id"])
    assert job["status"] == "failed" and "crashed" in job["reason"] and "SIGABRT" in job["reason"]
    assert client.get("/api/health").json()["status"] == "ok"
    assert wait_job(client, submit(client, bid, planner="bfs")["id"])["status"] == "solved"


def test_a_worker_killed_mid_job_fails_it_and_the_service_goes_on(client, long_doc):
    bid = create_board(client, long_doc)
    job = wait_progress(client, submit(client, bid, planner="bfs", timeout_s=120)["id"])
    os.kill(job["worker_pid"], signal.SIGKILL)
    ended = wait_job(client, job["id"])
    assert ended["status"] == "failed" and "killed" in ended["reason"], ended
    assert client.get("/api/health").json()["status"] == "ok"
    small = create_board(client, tiny_doc())
    assert wait_job(client, submit(client, small, planner="bfs")["id"])["status"] == "solved"


def test_a_job_over_its_memory_cap_fails_out_of_memory(tmp_path):
    with TestClient(app_for(make_settings(tmp_path / "t.db", job_max_mb=200))) as c:
        bid = create_board(c, tiny_doc())
        job = wait_job(c, submit(c, bid, planner="test-hog", timeout_s=60)["id"])
        assert job["status"] == "failed" and "out of memory" in job["reason"], job
        assert c.get("/api/health").json()["status"] == "ok"


def test_a_full_queue_answers_429(tmp_path, long_doc):
    with TestClient(app_for(make_settings(tmp_path / "t.db", workers=1, max_queue=1))) as c:
        bid = create_board(c, long_doc)
        running = wait_progress(c, submit(c, bid, planner="bfs", timeout_s=120)["id"])
        queued = submit(c, bid, planner="bfs", timeout_s=120)
        r = c.post("/api/jobs", json={"board_id": bid, "planner": "bfs"})
        assert r.status_code == 429
        assert r.json()["field"] == "queue" and "limit" in r.json()["problem"] and r.headers["retry-after"]
        for job in (queued, running):
            c.post(f"/api/jobs/{job['id']}/cancel")


def test_planner_needing_a_seed_is_refused_on_a_board_without_one(client):
    loose = create_board(client, tiny_doc())
    r = client.post("/api/jobs", json={"board_id": loose, "planner": "test-seed"})
    assert r.status_code == 422 and r.json()["field"] == "planner" and "seed" in r.json()["problem"]
    seeded = create_board(client, seeded_doc())
    assert client.post("/api/jobs", json={"board_id": seeded, "planner": "test-seed"}).status_code == 202


def test_jobs_are_listed_by_board_and_status(client):
    a, b = create_board(client, tiny_doc()), create_board(client, tiny_doc())
    ja = [submit(client, a, planner="bfs")["id"] for _ in range(2)]
    jb = submit(client, b, planner="test-crash")["id"]
    for j in (*ja, jb):
        wait_job(client, j)
    page = client.get("/api/jobs", params={"board_id": a}).json()
    assert [j["id"] for j in page["items"]] == ja and page["total"] == 2
    failed = client.get("/api/jobs", params={"status": "failed"}).json()
    assert [j["id"] for j in failed["items"]] == [jb]
    both = client.get("/api/jobs", params=[("status", "failed"), ("status", "solved")]).json()
    assert both["total"] == 3


def test_events_stream_progress_then_the_end(client, long_doc):
    bid = create_board(client, long_doc)
    job = submit(client, bid, planner="bfs", timeout_s=2)
    events: list[tuple[str, dict]] = []
    with client.stream("GET", f"/api/jobs/{job['id']}/events") as r:
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/event-stream")
        kind = None
        for line in r.iter_lines():
            if line.startswith("event: "):
                kind = line[7:]
            elif line.startswith("data: "):
                events.append((kind, json.loads(line[6:])))
    kinds = [k for k, _ in events]
    assert kinds[0] == "job" and kinds[-1] == "end" and "progress" in kinds
    progress = [d for k, d in events if k == "progress"]
    assert all({"nodes", "elapsed", "best_h"}.issubset(d) for d in progress)
    assert progress[-1]["nodes"] >= progress[0]["nodes"]
    assert events[-1][1]["status"] == "timeout"


def test_events_of_a_finished_job_end_at_once(client):
    bid = create_board(client, tiny_doc())
    job = wait_job(client, submit(client, bid, planner="bfs")["id"])
    with client.stream("GET", f"/api/jobs/{job['id']}/events") as r:
        text = "".join(r.iter_text())
    assert text.startswith("event: job") and "event: end" in text


def test_progress_history_is_kept(client, long_doc):
    bid = create_board(client, long_doc)
    job = wait_job(client, submit(client, bid, planner="bfs", timeout_s=1.5)["id"])
    snaps = client.get(f"/api/jobs/{job['id']}/progress").json()["snapshots"]
    assert snaps and all(s["nodes"] is not None for s in snaps)


@pytest.mark.parametrize("path", ["/api/jobs/{id}/solution", "/api/jobs/{id}/frames"])
def test_unfinished_jobs_have_no_solution_yet(client, long_doc, path):
    bid = create_board(client, long_doc)
    job = submit(client, bid, planner="bfs", timeout_s=60)
    r = client.get(path.format(id=job["id"]))
    assert r.status_code == 409 and r.json()["field"] == "status"
    client.post(f"/api/jobs/{job['id']}/cancel")
