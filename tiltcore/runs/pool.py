"""Where runs go: a pool of slots that takes tasks and says what becomes of them.

Two pools share one interface, :class:`Pool`: :class:`LocalPool` forks each
run from a launcher on this machine, and :class:`~tiltcore.runs.cluster.DaskPool`
sends each to a Dask worker, which runs it in a process of its own the same
way. The sweep (:func:`run_all`) and the service's dispatcher drive either
pool alike: fill the free slots, wait for events, act on them.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from multiprocessing.connection import wait as wait_any
from typing import Any, Callable, Iterable, Iterator, Literal, Protocol

from ..model import Instance
from ..result import Status
from .process import Launcher, PlannerRun, RunOutcome


@dataclass
class Task:
    """One run to do; ``key`` names it in every event about it."""

    key: Any
    instance: Instance
    planner: str
    timeout: float
    options: dict = field(default_factory=dict)
    max_nodes: int | None = None


@dataclass
class RunEvent:
    """News of a run: it started (``where``), reported ``progress``, ended (``outcome``) or was lost.

    A *lost* run left no outcome (its Dask future vanished with the
    scheduler's connection); ``reason`` says so, and the owner decides
    whether to run it again.
    """

    kind: Literal["started", "progress", "done", "lost"]
    key: Any
    where: dict | None = None
    progress: dict | None = None
    outcome: RunOutcome | None = None
    reason: str | None = None


class Pool(Protocol):
    """The verbs shared by the local pool and the Dask pool."""

    kind: str

    def free(self) -> int:
        """Runs that could start now."""

    def submit(self, task: Task) -> None:
        """Start a run; raises RunnerError if the pool cannot take one just now."""

    def cancel(self, key: Any) -> None:
        """Ask a run to stop; its end comes as an event (``cancelled``, or killed)."""

    def events(self, timeout: float) -> list[RunEvent]:
        """Wait at most ``timeout`` seconds for news and return all there is."""

    def wake(self) -> None:
        """Make a waiting :meth:`events` return early (from another thread)."""

    def keys(self) -> list:
        """Keys of the runs under way."""

    def close(self) -> None:
        """Stop every run (no events follow) and let go of the pool."""

    def stats(self) -> dict:
        """Slots, readiness and whatever the pool knows of its workers."""


def default_max_mb(parallel: int) -> float:
    """Memory cap per run: three quarters of the machine's RAM shared by ``parallel`` runs."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**20
    except (ValueError, OSError):  # pragma: no cover
        total = 8192.0
    return max(256.0, min(0.75 * total / max(1, parallel), 16384.0))


class LocalPool:
    """Up to ``workers`` runs at once, each forked from one launcher on this machine.

    The launcher is killed by Linux when the thread that made the pool ends,
    so make the pool on a thread that lives as long as it. A launcher that
    dies fails the runs it had and is started again. ``warm``: the launcher
    starts at once and loads every planner's kernels before its first run;
    else each run loads those of its planner, and the launcher starts with
    the first run (a pool that never runs one costs no process).
    """

    kind = "local"

    def __init__(
        self, workers: int, *, max_mb: float | None = None, grace: float = 3.0, nice: int = 0,
        preload: Iterable[str] = (), launcher: Launcher | None = None, warm: bool = True,
    ):
        self.workers = workers
        self.max_mb = max_mb
        self.grace = grace
        self._nice, self._preload, self._warm = nice, tuple(preload), warm
        self._own = launcher is None
        self.launcher: Launcher | None = launcher or (self._new_launcher() if warm else None)
        self.restarts = 0
        self.runs: dict[Any, PlannerRun] = {}
        self._news: list[RunEvent] = []
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)

    def _new_launcher(self) -> Launcher:
        return Launcher(warm=self._warm, nice=self._nice, preload=self._preload).start()

    @property
    def ready(self) -> bool:
        """True when a run could start now (a launcher still to be started counts as ready)."""
        return self.launcher is None or self.launcher.ready

    def free(self) -> int:
        return self.workers - len(self.runs) if self.ready else 0

    def submit(self, task: Task) -> None:
        if self.launcher is None:
            self.launcher = self._new_launcher()  # the first run waits the second or so it takes to start
        run = PlannerRun(self.launcher, task.instance, task.planner, task.timeout, options=task.options,
                         max_nodes=task.max_nodes, max_mb=self.max_mb, grace=self.grace).start()
        self.runs[task.key] = run
        self._news.append(RunEvent("started", task.key, where={"kind": self.kind, "pid": run.pid}))

    def cancel(self, key: Any) -> None:
        run = self.runs.get(key)
        if run is not None:
            run.cancel()

    def keys(self) -> list:
        return list(self.runs)

    def wake(self) -> None:
        if self._wake_w < 0:
            return  # closed
        try:
            os.write(self._wake_w, b"x")
        except OSError:
            pass  # a wake-up is already pending

    def events(self, timeout: float) -> list[RunEvent]:
        if self.launcher is not None and not self.launcher.alive:
            self._launcher_died()
        news, self._news = self._news, []
        handles: list = [h for r in self.runs.values() for h in r.handles()] + [self._wake_r]
        if not self.ready:
            handles.append(self.launcher)
        wait_any(handles, 0 if news else timeout)
        try:
            while os.read(self._wake_r, 4096):
                pass
        except OSError:
            pass
        for key, run in list(self.runs.items()):
            reports = run.poll()
            if reports:
                # the latest report stands for the others, but each shorter
                # plan an improving run found (a report with a length) is news
                kept = [r for r in reports[:-1] if r.get("length") is not None] + [reports[-1]]
                news.extend(RunEvent("progress", key, progress=r) for r in kept)
            if run.done:
                del self.runs[key]
                news.append(RunEvent("done", key, outcome=run.outcome))
        return news

    def _launcher_died(self) -> None:
        for key in list(self.runs):
            del self.runs[key]
            self._news.append(RunEvent("done", key, outcome=RunOutcome.ended(Status.FAILED, "worker launcher died")))
        self.restarts += 1
        time.sleep(min(5.0, 0.5 * self.restarts))
        self._own = True  # a shared launcher that died is replaced by one of this pool's own
        self.launcher = self._new_launcher() if self._warm else None

    def close(self) -> None:
        for run in self.runs.values():
            run.kill()
        self.runs.clear()
        if self._own and self.launcher is not None:
            self.launcher.stop()
        fds, self._wake_w = (self._wake_r, self._wake_w), -1
        for fd in fds:
            os.close(fd)

    def stats(self) -> dict:
        launcher = self.launcher
        return {"workers": self.workers, "running": len(self.runs), "ready": self.ready,
                "launcher_pid": launcher.pid if launcher else None, "launcher_restarts": self.restarts,
                "kernels": launcher.kernels if launcher else "ready"}


def run_all(
    tasks: Iterable[Task],
    pool: Pool,
    *,
    on_progress: Callable[[Any, dict], None] | None = None,
    on_lost: Callable[[Any, str], None] | None = None,
    stop: Callable[[], bool] | None = None,
) -> Iterator[tuple[Any, RunOutcome]]:
    """Do ``tasks`` in ``pool`` as slots free up; yield ``(key, outcome)`` as each ends.

    Tasks are taken lazily, in order. When ``stop`` turns true the running
    ones are cancelled (and still yielded) and no more are started: the
    building block of a resumable sweep. Lost runs are not yielded; they go
    to ``on_lost``.
    """
    todo = iter(tasks)
    exhausted = stopping = False
    while True:
        if not stopping and stop is not None and stop():
            stopping = True
            for key in pool.keys():
                pool.cancel(key)
        while not (exhausted or stopping) and pool.free() > 0:
            task = next(todo, None)
            if task is None:
                exhausted = True
                break
            pool.submit(task)
        if (exhausted or stopping) and not pool.keys():
            return
        for ev in pool.events(0.05):
            if ev.kind == "progress" and on_progress is not None:
                on_progress(ev.key, ev.progress)
            elif ev.kind == "lost" and on_lost is not None:
                on_lost(ev.key, ev.reason or "lost")
            elif ev.kind == "done":
                yield ev.key, ev.outcome
