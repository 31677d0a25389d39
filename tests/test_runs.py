"""tiltcore.runs: one planner run per process (deadline, memory cap, progress, stop), and the local pool."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

from procs import process_gone
from tiltcore import formats
from tiltcore.result import Status
from tiltcore.runs import Launcher, LocalPool, PlannerRun, RunOutcome, Task, describe_exit, run, run_all
from tiltcore.sim import verify
from tiltcore.warm import tiny_instances

#: The plugin with planners that misbehave on purpose (tests/tilt_test_planners.py).
PLUGIN = "tilt_test_planners"
#: A 40x40 board with 9 tiles that bfs cannot finish within these tests.
LONG = Path(__file__).resolve().parents[1] / "bench" / "instances" / "p1" / "cave_6_40_3_2_fixed_1.json"


@pytest.fixture(scope="module")
def launcher():
    lau = Launcher(preload=[PLUGIN]).start()
    assert lau.wait_ready(120)
    yield lau
    lau.stop()


@pytest.fixture(scope="module")
def tiny():
    return tiny_instances()[0]


@pytest.fixture(scope="module")
def big():
    return formats.load(LONG)


def test_a_run_returns_the_planners_verified_result(launcher, tiny):
    out = run(tiny, "bfs", 10, launcher=launcher)
    assert out.status == Status.SOLVED and out.result["verified"] and verify(tiny, out.result["moves"])
    assert out.killed is None and out.pid and out.worker and out.wall_s > 0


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


@pytest.fixture()
def pool(launcher):
    p = LocalPool(2, launcher=launcher)
    yield p
    p.close()


def test_run_all_runs_tasks_a_few_at_a_time_and_yields_every_one(pool, tiny):
    tasks = [Task(i, tiny, "bfs" if i % 2 else "test-crash", 10) for i in range(5)]
    seen = dict(run_all(tasks, pool))
    assert sorted(seen) == list(range(5))
    assert [seen[i].status for i in range(5)] == [Status.FAILED, Status.SOLVED] * 2 + [Status.FAILED]
    assert not pool.keys()


def test_run_all_stops_when_asked(pool, tiny):
    tasks = (Task(i, tiny, "test-sleep", 60) for i in range(10))
    progress = []
    out = list(run_all(tasks, pool, on_progress=lambda k, p: progress.append(k), stop=lambda: bool(progress)))
    assert len(out) == 2 and all(o.status == Status.CANCELLED for _, o in out)


def test_the_pool_reports_start_progress_and_end_of_each_run(pool, big):
    pool.submit(Task("a", big, "bfs", 1.0))
    kinds: list[str] = []
    end = time.monotonic() + 30
    while "done" not in kinds and time.monotonic() < end:
        for ev in pool.events(0.1):
            assert ev.key == "a"
            kinds.append(ev.kind)
            if ev.kind == "started":
                assert ev.where["kind"] == "local" and ev.where["pid"] > 0
            elif ev.kind == "done":
                assert ev.outcome.status == Status.TIMEOUT
    assert kinds[0] == "started" and "progress" in kinds and kinds[-1] == "done"


def test_a_pool_fills_no_more_slots_than_it_has(pool, tiny):
    assert pool.free() == 2
    pool.submit(Task(1, tiny, "test-sleep", 60))
    pool.submit(Task(2, tiny, "test-sleep", 60))
    assert pool.free() == 0 and sorted(pool.keys()) == [1, 2]
    for key in pool.keys():
        pool.cancel(key)
    ended = {}
    end = time.monotonic() + 30
    while len(ended) < 2 and time.monotonic() < end:
        ended.update({ev.key: ev.outcome for ev in pool.events(0.1) if ev.kind == "done"})
    assert {k: o.status for k, o in ended.items()} == {1: Status.CANCELLED, 2: Status.CANCELLED}
    assert pool.free() == 2


def test_a_pool_without_warm_up_starts_its_launcher_with_the_first_run(tiny):
    pool = LocalPool(1, warm=False)
    try:
        assert pool.launcher is None and pool.free() == 1
        assert pool.stats()["ready"] and pool.stats()["launcher_pid"] is None
        assert [o.status for _, o in run_all([Task(1, tiny, "bfs", 10)], pool)] == [Status.SOLVED]
        assert pool.launcher is not None and pool.stats()["launcher_pid"] == pool.launcher.pid
    finally:
        pool.close()


def test_a_pool_whose_shared_launcher_dies_goes_on_with_its_own(tiny):
    shared = Launcher(warm=False).start()
    assert shared.wait_ready(120)
    pool = LocalPool(1, launcher=shared, warm=False)
    try:
        shared.stop()
        assert pool.events(0.1) == [] and pool.launcher is None and pool.stats()["launcher_restarts"] == 1
        assert [o.status for _, o in run_all([Task(1, tiny, "bfs", 10)], pool)] == [Status.SOLVED]
        own = pool.launcher
    finally:
        pool.close()
    assert own is not None and process_gone(own.pid)  # the pool stops the launcher it started


def test_an_outcome_survives_a_round_trip_through_a_dict(launcher, tiny):
    out = run(tiny, "bfs", 10, launcher=launcher)
    back = RunOutcome.from_dict(out.to_dict())
    assert back == out and isinstance(back.status, Status)


def test_a_killed_test_run_leaves_no_child_behind(tmp_path) -> None:
    # a stand-in for pytest starts a child the way the tests start theirs, then dies of SIGKILL
    import subprocess
    import sys
    import textwrap

    script = textwrap.dedent("""
        import subprocess, sys, time
        sys.path.insert(0, sys.argv[1])
        from procs import owned
        child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"], preexec_fn=owned)
        print(child.pid, flush=True)
        time.sleep(600)
    """)
    runner = subprocess.Popen([sys.executable, "-c", script, str(Path(__file__).resolve().parent)],
                              stdout=subprocess.PIPE, text=True)
    child = int(runner.stdout.readline())
    runner.send_signal(signal.SIGKILL)
    runner.wait(10)
    assert process_gone(child)
