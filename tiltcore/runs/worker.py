"""The Dask worker's side of a run: one launcher per worker process, and the task that uses it.

Start workers with ``dask worker ADDRESS --preload tiltcore.runs.worker``:
the preload hook warms the worker's launcher when the worker starts, so
the first run does not wait for the kernels to load.
"""

from __future__ import annotations

import threading
import time
from typing import Any, Callable, Sequence

from ..result import Status
from .pool import Task, default_max_mb
from .process import Launcher, PlannerRun, RunOutcome, load_average

#: Seconds between two looks at a run's stop event.
REMOTE_STOP_POLL = 0.25

_launchers: dict[tuple[str, ...], Launcher] = {}
_launchers_lock = threading.Lock()


def worker_launcher(preload: Sequence[str] = ()) -> Launcher:
    """This process's launcher for runs (one per set of plugin modules), started once.

    The launcher asks Linux to kill it when the *thread* that started it
    ends, and Dask's task threads come and go; so it is started from a
    thread of its own that lives as long as the process.
    """
    key = tuple(preload)
    with _launchers_lock:
        lau = _launchers.get(key)
        if lau is not None and lau.alive:
            return lau
        box: list[Launcher] = []
        started = threading.Event()

        def own() -> None:
            box.append(Launcher(preload=key).start())
            started.set()
            threading.Event().wait()  # keep this thread, and so the launcher, alive

        threading.Thread(target=own, name="tilt-launcher-owner", daemon=True).start()
        started.wait()
        _launchers[key] = box[0]
        return box[0]


def dask_setup(worker: Any) -> None:
    """Dask preload hook: warm a launcher when the worker starts."""
    worker_launcher()


def _remote_stop(event_name: str | None) -> Callable[[], bool]:
    """A stop check for a run on a Dask worker: the named event, or the task no longer wanted."""
    from distributed import Event, get_worker
    from distributed.worker import thread_state

    event = Event(event_name) if event_name else None
    worker = get_worker()
    key = getattr(thread_state, "key", None)
    state = {"last": 0.0, "stop": False}

    def stop() -> bool:
        now = time.monotonic()
        if state["stop"] or now - state["last"] < REMOTE_STOP_POLL:
            return state["stop"]
        state["last"] = now
        try:
            if event is not None and event.is_set():
                state["stop"] = True
        except Exception:  # the scheduler is unreachable: the task will be lost anyway
            pass
        if key is not None:
            ts = worker.state.tasks.get(key)
            if ts is None or ts.state in ("cancelled", "released", "forgotten"):
                state["stop"] = True  # its client went away or cancelled it
        return state["stop"]

    return stop


def run_remote(
    task: Task,
    *,
    max_mb: float | None = None,
    grace: float = 3.0,
    preload: Sequence[str] = (),
    stop_event: str | None = None,
    topic: str | None = None,
    tag: Any = None,
) -> dict:
    """Do ``task`` on the Dask worker it landed on, in a process of its own.

    ``stop_event`` names a distributed Event that stops the run when set;
    with ``topic``, the run's start (``{"tag", "event": "started", "pid",
    "worker"}``) and its progress reports (``"event": "progress"``) are
    published with ``log_event`` for a client subscribed to the topic.
    Returns the run's :class:`RunOutcome` as a dict, ``worker`` being this
    worker's address. A run whose options name a cluster (``dask``: a
    portfolio whose members run there) gives up its place in the worker's
    thread pool while it waits, so that its members can run beside it.
    """
    from distributed import get_worker

    worker = get_worker()
    if max_mb is None:
        max_mb = default_max_mb(worker.state.nthreads)
    lau = worker_launcher(preload)
    stop = _remote_stop(stop_event)
    if stop():
        return RunOutcome.ended(Status.CANCELLED, "cancelled", worker=worker.address, load=load_average()).to_dict()
    run = PlannerRun(lau, task.instance, task.planner, task.timeout, options=task.options, max_nodes=task.max_nodes,
                     max_mb=max_mb, grace=grace)
    run.start()
    if task.options.get("dask"):
        # the run puts its own parts on the cluster and mostly waits for them:
        # its thread leaves the worker's pool so that they find room
        from distributed import secede

        secede()

    def publish(msg: dict) -> None:
        if topic:
            worker.log_event(topic, {"tag": tag, **msg})

    publish({"event": "started", "pid": run.pid, "worker": worker.address})
    outcome = run.wait(lambda report: publish({"event": "progress", "progress": report}), stop)
    outcome.worker = worker.address
    return outcome.to_dict()
