"""tiltcore.runner: one planner run per process, with deadline, memory cap, progress and stop.

(Kept with the service tests: the executor is its first user.)
"""

from __future__ import annotations

import os
import signal
import time

import pytest

from service_support import LONG, PLUGIN, process_gone, tiny_doc
from tiltcore import formats
from tiltcore.runner import Launcher, PlannerRun, describe_exit, run


@pytest.fixture(scope="module")
def launcher():
    lau = Launcher(preload=[PLUGIN]).start()
    assert lau.wait_ready(120)
    yield lau
    lau.stop()


@pytest.fixture(scope="module")
def tiny():
    return formats.from_data(tiny_doc())


@pytest.fixture(scope="module")
def big():
    return formats.loads(LONG.read_text())


def test_a_run_returns_the_planners_verified_result(launcher, tiny):
    out = run(tiny, "bfs", 10, launcher=launcher)
    assert out.status == "solved" and out.result["moves"] == "W" and out.result["verified"]
    assert out.killed is None


def test_progress_streams_while_the_planner_works(launcher, big):
    reports = []
    out = run(big, "bfs", 1.5, launcher=launcher, on_progress=reports.append)
    assert out.status == "timeout"
    assert len(reports) >= 2 and reports[-1]["nodes"] >= reports[0]["nodes"] > 0
    assert {"nodes", "frontier", "best_h", "elapsed", "phase"}.issubset(reports[0])


def test_stop_cancels_a_run(launcher, big):
    seen = []
    out = run(big, "bfs", 60, launcher=launcher, on_progress=seen.append, stop=lambda: len(seen) >= 1)
    assert out.status == "cancelled" and out.killed is None


def test_a_run_that_ignores_stop_is_killed(launcher, tiny):
    r = PlannerRun(launcher, tiny, "test-sleep", 60).start()
    seen = []
    out = r.wait(on_progress=seen.append, stop=lambda: bool(seen))
    assert out.status == "cancelled" and out.killed == "cancel"
    assert process_gone(r.pid)


def test_a_run_past_its_deadline_is_killed(launcher, tiny):
    r = PlannerRun(launcher, tiny, "test-sleep", 0.3, grace=0.2).start()
    out = r.wait()
    assert out.status == "timeout" and out.killed == "deadline" and "deadline" in out.reason
    assert process_gone(r.pid)


def test_a_crash_is_reported_with_its_signal(launcher, tiny):
    out = run(tiny, "test-crash", 10, launcher=launcher)
    assert out.status == "failed" and "SIGABRT" in out.reason and out.exitcode == -signal.SIGABRT


def test_a_run_killed_from_outside_is_failed(launcher, big):
    r = PlannerRun(launcher, big, "bfs", 60).start()
    first = []
    while not first:
        time.sleep(0.05)
        first = r.poll()
    os.kill(r.pid, signal.SIGKILL)
    out = r.wait()
    assert out.status == "failed" and "SIGKILL" in out.reason


def test_the_memory_cap_holds(launcher, tiny):
    out = run(tiny, "test-hog", 30, launcher=launcher, max_mb=150)
    assert out.status == "budget" and "out of memory" in out.reason


def test_an_unknown_planner_fails_without_a_crash(launcher, tiny):
    out = run(tiny, "no-such-planner", 5, launcher=launcher)
    assert out.status == "failed" and "unknown planner" in out.reason


def test_stopping_the_launcher_ends_its_runs(tiny):
    lau = Launcher(preload=[PLUGIN]).start()
    assert lau.wait_ready(120)
    r = PlannerRun(lau, tiny, "test-sleep", 60).start()
    lau.stop()
    assert process_gone(r.pid)


def test_exit_descriptions():
    assert "SIGKILL" in describe_exit(-9) and "out of memory" in describe_exit(-9)
    assert "code 3" in describe_exit(3)


def test_run_all_runs_tasks_a_few_at_a_time_and_yields_every_one(launcher, tiny):
    from tiltcore.runner import Task, run_all

    tasks = [Task(i, tiny, "bfs" if i % 2 else "test-crash", 10) for i in range(5)]
    seen = dict(run_all(tasks, 2, launcher=launcher))
    assert sorted(seen) == list(range(5))
    assert all(seen[i].status == ("solved" if i % 2 else "failed") for i in range(5))


def test_run_all_stops_when_asked(launcher, tiny):
    from tiltcore.runner import Task, run_all

    tasks = (Task(i, tiny, "test-sleep", 60) for i in range(10))
    progress = []
    out = list(run_all(tasks, 2, launcher=launcher, on_progress=lambda k, p: progress.append(k), stop=lambda: bool(progress)))
    assert len(out) == 2 and all(o.status == "cancelled" for _, o in out)
