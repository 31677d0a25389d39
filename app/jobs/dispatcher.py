"""The dispatcher: one thread between the store's job queue and a pool of runs.

It claims queued jobs while the pool has a free slot, hands each to the
pool (:mod:`tiltcore.runs`), writes progress, forwards cancel requests
(made here or, seen in the store, by another process) and records exactly
one end state per job. The executors differ only in the pool they make:
local processes (:mod:`.local`) or a Dask cluster (:mod:`.dask`). Nothing
here runs on the event loop, and nothing a planner does can block it.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any

from tiltcore.runs import Pool, RunEvent, RunnerError, Task

from ..store import MAX_ATTEMPTS, Store
from .base import job_end, job_instance

log = logging.getLogger("tilt.jobs")

#: Seconds between two looks at the store for cancel requests made elsewhere.
CANCEL_SCAN = 1.0
#: Seconds between two looks at the queue when nobody knocked (jobs queued by another process).
CLAIM_EVERY = 1.0
#: Seconds between attempts to make the pool (reach the scheduler), at most.
RECONNECT_MAX = 10.0


class Dispatcher:
    """Runs the store's queued jobs in the pool that :meth:`make_pool` makes.

    Subclasses say where runs go; everything else (claiming, progress,
    cancels, results, recovery, shutdown) is here, once.
    """

    kind = "pool"

    def __init__(self, store: Store, tick: float = 0.05):
        self.store = store
        self.tick = tick
        self.pool: Pool | None = None
        self.recovered: tuple[list[int], list[int]] = ([], [])
        self.connect_failures = 0
        self.last_error: str | None = None
        self._running: dict[int, dict] = {}  # job id -> the claimed job
        self._cancels: set[int] = set()
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None
        self._claim = True  # look at the queue on the next step
        self._last_claim = 0.0
        self._last_scan = 0.0

    # -- where runs go (subclasses) ---------------------------------------------------------
    def make_pool(self) -> Pool:
        """The pool jobs run in; made on the dispatcher's thread, which lives as long as it."""
        raise NotImplementedError

    def pool_closed(self) -> None:
        """Let go of whatever :meth:`make_pool` set up besides the pool."""

    def where(self) -> dict:
        """What the store records as a claimed job's worker until its run says more."""
        return {"kind": self.kind}

    def describe(self) -> dict:
        """Figures of this executor for the health route, besides the pool's own."""
        return {}

    # -- the API's verbs ------------------------------------------------------------------
    def start(self) -> None:
        """Recover the jobs a previous run left behind and start the dispatcher thread."""
        self.recovered = self.store.recover()
        again, failed = self.recovered
        if again:
            log.warning("jobs interrupted by the last stop, queued again: %s", again)
        if failed:
            log.warning("jobs interrupted twice, marked failed: %s", failed)
        self._thread = threading.Thread(target=self._loop, name=f"tilt-{self.kind}-dispatcher", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the running jobs and put them back in the queue for the next start."""
        self._stopping.set()
        self._wake()
        if self._thread is not None:
            self._thread.join(timeout=60)

    def notify(self) -> None:
        """A job was queued: take it if a slot is free."""
        self._claim = True
        self._wake()

    def cancel(self, job_id: int) -> None:
        """Stop a running job (its cancel request is already in the store)."""
        with self._lock:
            self._cancels.add(job_id)
        self._wake()

    def stats(self) -> dict:
        """Slots, running jobs and readiness, for the health route."""
        pool = self.pool
        thread_ok = self._thread is not None and self._thread.is_alive()
        out: dict[str, Any] = {"kind": self.kind, "workers": 0, "running": len(self._running), "ready": False}
        if pool is not None:
            out.update(pool.stats())
            out["running"] = len(self._running)
        # Not reaching the cluster leaves the service unable to run jobs: report it down.
        out["alive"] = bool(thread_ok and (pool is not None or not self.connect_failures))
        out.update(self.describe())
        return out

    def _wake(self) -> None:
        if self.pool is not None:
            self.pool.wake()

    # -- the dispatcher thread ------------------------------------------------------------
    def _loop(self) -> None:
        delay = 0.5
        while not self._stopping.is_set() and self.pool is None:
            try:
                self.pool = self.make_pool()
                self.connect_failures, self.last_error = 0, None
            except Exception as e:  # say, the scheduler is not up yet (compose starts them together)
                self.connect_failures += 1
                self.last_error = str(e)
                log.warning("%s; trying again in %.0f s", self.last_error, delay)
                self._stopping.wait(delay)
                delay = min(RECONNECT_MAX, 2 * delay)
        while not self._stopping.is_set():
            try:
                self._step()
            except Exception:  # keep dispatching whatever one job did
                log.exception("dispatcher step failed")
                time.sleep(0.5)
        self._shutdown()

    def _step(self) -> None:
        pool = self.pool
        assert pool is not None
        now = time.monotonic()
        if (self._claim or now - self._last_claim > CLAIM_EVERY) and pool.free() > 0:
            self._claim = False
            self._last_claim = now
            self._fill_slots(pool)
        for event in pool.events(self.tick):
            self._on(event)
        self._forward_cancels(pool)

    def task_options(self, job: dict) -> dict:
        """The planner options a job's run gets: the job's own."""
        return dict(job["options"] or {})

    def _fill_slots(self, pool: Pool) -> None:
        while pool.free() > 0 and not self._stopping.is_set():
            job = self.store.claim_next(self.where())
            if job is None:
                return
            job_id = int(job["id"])
            try:
                task = Task(job_id, job_instance(self.store, job), job["planner"], job["timeout_s"],
                            options=self.task_options(job), max_nodes=job["max_nodes"])
            except Exception as e:  # the board vanished or the start positions no longer fit
                self.store.finish_job(job_id, "failed", f"cannot load the instance: {e}", None)
                continue
            try:
                pool.submit(task)
            except RunnerError as e:  # the launcher is restarting: try again shortly
                log.warning("could not start job %s: %s", job_id, e)
                self.store.requeue(job_id, count_attempt=False)
                return
            except Exception as e:
                log.exception("could not start job %s", job_id)
                self.store.finish_job(job_id, "failed", f"could not start a run: {e}", None)
                continue
            self._running[job_id] = job
            if job["cancel_requested"]:
                job["cancel_sent"] = True
                pool.cancel(job_id)

    def _on(self, event: RunEvent) -> None:
        job_id = event.key
        if job_id not in self._running:
            return
        if event.kind == "started":
            self.store.set_worker(job_id, event.where or self.where())
        elif event.kind == "progress":
            self.store.record_progress(job_id, event.progress or {})
        elif event.kind == "done":
            self._record(job_id, event)
            self._claim = True
        elif event.kind == "lost":
            job = self._running.pop(job_id)
            self._claim = True
            if int(job["attempts"]) < MAX_ATTEMPTS:
                log.warning("job %s: %s; queued again", job_id, event.reason)
                self.store.requeue(job_id, count_attempt=True)
            else:
                self.store.finish_job(job_id, "failed", f"{event.reason}, twice", None)

    def _record(self, job_id: int, event: RunEvent) -> None:
        """Write the job's end state; the job is forgotten only once that is stored."""
        out = event.outcome
        assert out is not None
        status, reason = job_end(out, bool(self._running[job_id].get("cancel_sent")))
        result = dict(out.result)
        result["process"] = out.process()
        self.store.finish_job(job_id, status, reason, result)
        del self._running[job_id]
        log.info("job %s: %s%s", job_id, status, f" ({reason})" if reason else "")

    def _forward_cancels(self, pool: Pool) -> None:
        with self._lock:
            ids, self._cancels = self._cancels, set()
        now = time.monotonic()
        if self._running and now - self._last_scan > CANCEL_SCAN:
            self._last_scan = now
            ids |= self.store.cancel_requested(self._running)
        for job_id in ids:
            job = self._running.get(job_id)
            if job is not None and not job.get("cancel_sent"):
                job["cancel_sent"] = True
                pool.cancel(job_id)

    def _shutdown(self) -> None:
        """Stop every run and put its job back in the queue."""
        if self.pool is not None:
            self.pool.close()
        for job_id in self._running:
            self.store.requeue(job_id, count_attempt=False)
        self._running.clear()
        self.pool_closed()
