"""One planner run on one instance in an isolated child process.

Every run gets a process of its own, with an address-space cap, a hard
deadline (killed at ``timeout + grace``), a stream of progress reports and a
stop request that ends it within a second. The local pool, Dask workers,
``tilt bench`` and the service all run planners through this, so a planner
that crashes, runs out of memory or ignores its deadline costs one run,
never the caller.

Forking a fresh Python for every run would spend seconds loading numba's
compiled kernels each time, so runs are forked from a *launcher*: one
single-threaded helper process that imports the planners, runs each once on
a tiny instance (loading every kernel) and then only forks. The launcher
talks to its owner over a Unix socket pair; each run talks over its own
socket pair, whose far end the launcher hands to the forked child.

This module is the owner's side of one run (:class:`PlannerRun`,
:func:`run`). The rest lives in modules of their own, and the names other
code takes from here are re-exported:

- :mod:`.protocol`: the messages, :class:`RunOutcome` and the wording of
  runs that ended without a result;
- :mod:`.launcher`: :class:`Launcher`, the owner's handle on the launcher;
- :mod:`.child`: the launcher process and the forked runs themselves.
"""

from __future__ import annotations

import itertools
import os
import signal
import threading
import time
from multiprocessing.connection import Connection
from multiprocessing.connection import wait as wait_any
from typing import Callable

from ..model import Instance
from ..result import Status, finite
from .child import STOP_POLL, launcher_main
from .launcher import Launcher
from .protocol import RunnerError, RunOutcome, _ended, _Exit, describe_exit, load_average

__all__ = [
    "CANCEL_GRACE", "EXIT_REPORT_WAIT", "STOP_POLL", "Launcher", "PlannerRun", "RunOutcome", "RunnerError",
    "default_launcher", "describe_exit", "launcher_main", "load_average", "run",
]

#: Seconds between a stop request and a hard kill if the planner has not stopped.
CANCEL_GRACE = 0.5
#: Seconds the owner waits for the launcher's exit report after a run's socket closed.
EXIT_REPORT_WAIT = 1.0


# -- one run, owner side ----------------------------------------------------------------

_tokens = itertools.count(1)


class PlannerRun:
    """One planner run in its own process: start, poll, cancel, kill.

    ``max_mb`` caps the memory a run may take beyond the launcher's own
    footprint (its address space is limited to that much more); the planner
    gets 85 % of it as its budget so it stops with ``budget`` before the cap
    hits. The owner kills the run at ``timeout + grace`` seconds.
    """

    def __init__(
        self,
        launcher: Launcher,
        instance: Instance,
        planner: str,
        timeout: float,
        *,
        options: dict | None = None,
        max_nodes: int | None = None,
        max_mb: float | None = None,
        grace: float = 3.0,
    ):
        self.launcher = launcher
        self.token = next(_tokens)
        self.job = {
            "instance": instance, "planner": planner, "timeout": float(timeout),
            "options": dict(options or {}), "max_nodes": max_nodes,
            "cap_mb": max_mb, "budget_mb": 0.85 * max_mb if max_mb else None,
        }
        self.timeout = float(timeout)
        self.grace = grace
        self.pid: int | None = None
        self.outcome: RunOutcome | None = None
        self.started_at: float | None = None
        self._conn: Connection | None = None
        self._result: dict | None = None
        self._eof_at: float | None = None
        self._cancel_at: float | None = None

    @property
    def done(self) -> bool:
        return self.outcome is not None

    @property
    def cancelling(self) -> bool:
        return self._cancel_at is not None

    def start(self) -> "PlannerRun":
        """Fork the child and hand it the job."""
        self.pid, self._conn = self.launcher.launch(self.token)
        self.started_at = time.monotonic()
        try:
            self._conn.send(self.job)
        except OSError:
            self._eof_at = time.monotonic()
        return self

    def handles(self) -> list:
        """What to wait on (with multiprocessing.connection.wait) for news of this run."""
        return [self._conn] if self._conn is not None and not self.done else []

    def poll(self) -> list[dict]:
        """Progress reports since the last poll; ends the run when it is over."""
        if self.done or self._conn is None:
            return []
        reports: list[dict] = []
        while self._eof_at is None:
            try:
                if not self._conn.poll():
                    break
                kind, body = self._conn.recv()
            except (EOFError, OSError):
                self._eof_at = time.monotonic()
                break
            if kind == "progress":
                reports.append(body)
            elif kind == "result":
                self._result = body
        now = time.monotonic()
        if self._result is not None:
            self._finish(self._result["status"], self._result, self._result.get("reason"))
        elif self._eof_at is not None:
            info = self.launcher.exit_of(self.token)
            if info is not None or now - self._eof_at > EXIT_REPORT_WAIT:
                code = info.exitcode if info else None
                if self._cancel_at is not None:
                    self._finish(Status.CANCELLED, _ended(Status.CANCELLED, "cancelled"), "cancelled", info)
                else:
                    reason = describe_exit(code)
                    self._finish(Status.FAILED, _ended(Status.FAILED, reason), reason, info)
        elif now > self.started_at + self.timeout + self.grace:
            self.kill()
            reason = f"killed at the deadline ({self.timeout:g} s + {self.grace:g} s grace): the planner did not stop"
            self._finish(Status.TIMEOUT, _ended(Status.TIMEOUT, reason, seconds=now - self.started_at), reason, killed="deadline")
        elif self._cancel_at is not None and now > self._cancel_at + CANCEL_GRACE:
            self.kill()
            self._finish(Status.CANCELLED, _ended(Status.CANCELLED, "cancelled"), "cancelled; killed", killed="cancel")
        return reports

    def cancel(self) -> None:
        """Ask the planner to stop; the run is killed if it has not within CANCEL_GRACE."""
        if self.done or self._cancel_at is not None:
            return
        self._cancel_at = time.monotonic()
        try:
            if self._conn is not None:
                self._conn.send("stop")
        except OSError:
            pass

    def kill(self) -> None:
        """Kill the child at once (SIGKILL) if it may still be running."""
        if self.pid and self._eof_at is None and not self.done:
            try:
                os.kill(self.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass

    def _finish(self, status: Status | str, result: dict, reason: str | None, info: _Exit | None = None, killed: str | None = None) -> None:
        if info is None and killed is None:
            info = self.launcher.exit_of(self.token)
        if info is None:
            self.launcher.forget(self.token)
        wall = time.monotonic() - (self.started_at or time.monotonic())
        self.outcome = RunOutcome(
            Status(status), finite(result), reason, info.exitcode if info else None, killed,
            info.max_rss_mb if info else None, info.cpu_s if info else None, round(wall, 4), self.pid,
            self.launcher.host, load_average(),
        )
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    def wait(self, on_progress: Callable[[dict], None] | None = None, stop: Callable[[], bool] | None = None) -> RunOutcome:
        """Block until the run ends, passing progress on and honouring ``stop``."""
        while not self.done:
            handles = self.handles()
            if handles:
                wait_any(handles, 0.05)
            for p in self.poll():
                if on_progress:
                    on_progress(p)
            if stop is not None and not self.cancelling and stop():
                self.cancel()
        assert self.outcome is not None
        return self.outcome


_default: Launcher | None = None
_default_lock = threading.Lock()


def default_launcher() -> Launcher:
    """A process-wide launcher, started on first use and stopped at exit."""
    global _default
    with _default_lock:
        if _default is None or not _default.alive:
            import atexit

            _default = Launcher().start()
            atexit.register(_default.stop)
        return _default


def run(
    instance: Instance,
    planner: str,
    timeout: float,
    *,
    options: dict | None = None,
    max_nodes: int | None = None,
    max_mb: float | None = None,
    grace: float = 3.0,
    on_progress: Callable[[dict], None] | None = None,
    stop: Callable[[], bool] | None = None,
    launcher: Launcher | None = None,
) -> RunOutcome:
    """Run ``planner`` on ``instance`` in a child process and wait for the outcome.

    Parameters
    ----------
    instance, planner, timeout, options, max_nodes
        What :func:`tiltcore.planners.solve` takes.
    max_mb : float, optional
        Memory cap of the run's process beyond the launcher's own footprint.
    grace : float
        Seconds past ``timeout`` before the process is killed.
    on_progress, stop : callable, optional
        Receive progress dicts; return True to cancel the run.
    launcher : Launcher, optional
        The launcher to fork from (a process-wide one by default).

    Returns
    -------
    RunOutcome
        The planner's result, or what ended its process.
    """
    r = PlannerRun(
        launcher or default_launcher(), instance, planner, timeout,
        options=options, max_nodes=max_nodes, max_mb=max_mb, grace=grace,
    )
    return r.start().wait(on_progress, stop)
