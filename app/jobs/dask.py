"""The Dask executor: the service's jobs run on a Dask cluster (TILT_DASK_SCHEDULER).

Same verbs as :class:`app.jobs.local.LocalExecutor`. One dispatcher thread
claims queued jobs while the cluster has a free worker thread and submits
each as a task (:func:`tiltcore.bench.run_remote`), which runs the planner
in a capped, killable process of its own on the worker, as locally.

- Progress: the task publishes its start (with the run's pid) and its
  progress reports with ``log_event`` under a topic of this executor; the
  client's subscription hands them to the dispatcher, which writes them to
  the store.
- Cancel: each job has a distributed ``Event``; setting it makes the task
  cancel its run within a second. A task whose future is cancelled (the
  service stopping) stops its run too.
- End: the task's outcome becomes the job's end state through
  :func:`app.jobs.base.job_end`; a task lost with its worker is retried by
  Dask, and if the cluster gives up the job fails with the reason.

``TILT_DASK_SCHEDULER=local`` starts a LocalCluster of ``TILT_WORKERS``
worker processes inside the service, for trying this out on one machine.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
import uuid
from dataclasses import dataclass, field
from typing import Any

from tiltcore.bench import run_remote
from tiltcore.runner import Outcome

from ..settings import Settings
from ..store import Store
from .base import job_end, job_instance
from .local import LocalExecutor

log = logging.getLogger("tilt.jobs")

#: Seconds between two looks at the queue when nobody knocked.
CLAIM_EVERY = 1.0
#: Seconds between two looks at the cluster's size.
CLUSTER_LOOK = 2.0
#: Seconds a cancelled job may take to come back before its future is dropped and the job marked cancelled.
CANCEL_GIVE_UP = 10.0
#: Seconds one attempt to reach the scheduler may take.
CONNECT_TIMEOUT = 10.0
#: Seconds between attempts to reach the scheduler, at most.
RECONNECT_MAX = 10.0


@dataclass
class _Job:
    """A job on the cluster: its future, its cancel event, what the worker said of it."""

    job_id: int
    future: Any
    event: str
    attempts: int
    cancel_at: float | None = None
    worker: dict = field(default_factory=dict)
    executor: Any = None

    def cancel(self) -> None:
        """Ask the task to stop its run (once; later calls do nothing)."""
        if self.cancel_at is None and self.executor is not None:
            self.executor._cancel_run(self)


class DaskExecutor:
    """Runs the service's jobs on the Dask cluster at ``settings.dask_scheduler``."""

    kind = "dask"

    def __init__(self, settings: Settings, store: Store, tick: float = 0.1):
        self.settings = settings
        self.store = store
        self.address = settings.dask_scheduler or "local"
        self.tick = tick
        self.topic = f"tilt-jobs-{uuid.uuid4().hex[:12]}"
        self.runs: dict[int, _Job] = {}
        self.recovered: tuple[list[int], list[int]] = ([], [])
        self.client: Any = None
        self.cluster: Any = None
        self.connect_failures = 0
        self.last_error: str | None = None
        self._threads = 0
        self._dask_workers = 0
        self._looked = 0.0
        self._news: queue.SimpleQueue = queue.SimpleQueue()
        self._cancels: set[int] = set()
        self._cancel_lock = threading.Lock()
        self._wake = threading.Event()
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None
        self._claim = True
        self._last_claim = 0.0
        self._last_scan = 0.0

    # -- the API's verbs ---------------------------------------------------------------
    #: Recover the store's interrupted jobs and start the dispatcher thread (on ``_loop``), as locally.
    start = LocalExecutor.start

    def stop(self) -> None:
        self._stopping.set()
        self.notify()
        if self._thread is not None:
            self._thread.join(timeout=60)

    def notify(self) -> None:
        self._claim = True
        self._wake.set()

    def cancel(self, job_id: int) -> None:
        with self._cancel_lock:
            self._cancels.add(job_id)
        self._wake.set()

    def stats(self) -> dict:
        connected = self.client is not None and self.client.status == "running"
        thread_ok = self._thread is not None and self._thread.is_alive()
        return {
            "kind": self.kind,
            "scheduler": self.address,
            "workers": self._threads,
            "dask_workers": self._dask_workers,
            "running": len(self.runs),
            "ready": bool(connected and self._threads > 0),
            # Not reaching the scheduler leaves the service unable to run jobs: report it down.
            "alive": bool(thread_ok and (connected or not self.connect_failures)),
            "connect_failures": self.connect_failures,
            "last_error": self.last_error,
            "job_max_mb": self.settings.job_max_mb,
        }

    # -- the dispatcher thread ----------------------------------------------------------
    def _loop(self) -> None:
        delay = 0.5
        while not self._stopping.is_set() and self.client is None:
            try:
                self._connect()
            except Exception as e:  # the scheduler is not up yet (compose starts them together)
                self.connect_failures += 1
                self.last_error = f"cannot reach the Dask scheduler at {self.address}: {e}"
                log.warning("%s; trying again in %.0f s", self.last_error, delay)
                self._stopping.wait(delay)
                delay = min(RECONNECT_MAX, 2 * delay)
        while not self._stopping.is_set():
            try:
                self._step()
            except Exception:  # keep dispatching whatever one job did
                log.exception("dask executor step failed")
                time.sleep(0.5)
        self._shutdown()

    def _connect(self) -> None:
        from distributed import Client, LocalCluster

        if self.address == "local":
            self.cluster = LocalCluster(
                n_workers=self.settings.workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                dashboard_address=":0", memory_limit=0,
            )
            client = Client(self.cluster, set_as_default=False)
        else:
            client = Client(self.address, timeout=CONNECT_TIMEOUT, set_as_default=False)
        client.subscribe_topic(self.topic, self._on_event)
        self.client = client
        self.connect_failures = 0
        self.last_error = None
        self._look(force=True)
        log.info("jobs run on the Dask cluster at %s (%d worker threads)", self.address, self._threads)

    def _on_event(self, event: tuple) -> None:
        """Subscription handler (on the client's event loop): pass the news on."""
        self._news.put(event[1])
        self._wake.set()

    def _look(self, force: bool = False) -> None:
        now = time.monotonic()
        if force or now - self._looked > CLUSTER_LOOK:
            self._looked = now
            threads = self.client.nthreads()
            self._threads = sum(threads.values())
            self._dask_workers = len(threads)

    def _step(self) -> None:
        self._look()
        now = time.monotonic()
        if len(self.runs) < self._threads and (self._claim or now - self._last_claim > CLAIM_EVERY):
            self._claim = False
            self._last_claim = now
            self._fill_slots()
        self._wake.wait(self.tick)
        self._wake.clear()
        self._take_news()
        self._forward_cancels()
        for job_id, job in list(self.runs.items()):
            if job.future.done():
                self._record(job)
                self._claim = True
            elif job.cancel_at is not None and time.monotonic() > job.cancel_at + CANCEL_GIVE_UP:
                job.future.cancel()
                self._end(job, "cancelled", "cancelled; the cluster did not answer, the task was dropped", None)

    def _fill_slots(self) -> None:
        while len(self.runs) < self._threads and not self._stopping.is_set():
            job = self.store.claim_next({"kind": self.kind, "scheduler": self.address})
            if job is None:
                return
            try:
                inst = job_instance(self.store, job)
            except Exception as e:  # the board vanished or the start positions no longer fit
                self.store.finish_job(job["id"], "failed", f"cannot load the instance: {e}", None)
                continue
            job_id = int(job["id"])
            event = f"{self.topic}-cancel-{job_id}"
            s = self.settings
            try:
                fut = self.client.submit(
                    run_remote, inst, job["planner"], job["timeout_s"], options=job["options"] or {},
                    max_nodes=job["max_nodes"], max_mb=s.job_max_mb, grace=s.job_grace, preload=s.planner_modules,
                    stop_event=event, topic=self.topic, tag=job_id,
                    key=f"tilt-job-{job_id}-{uuid.uuid4().hex[:8]}", pure=False,
                )
            except Exception as e:
                log.warning("could not submit job %s: %s", job_id, e)
                self.store.requeue(job_id, count_attempt=False)
                return
            self.runs[job_id] = _Job(job_id, fut, event, int(job["attempts"]), executor=self)
            if job["cancel_requested"]:
                self.runs[job_id].cancel()

    def _take_news(self) -> None:
        while True:
            try:
                msg = self._news.get_nowait()
            except queue.Empty:
                return
            job = self.runs.get(msg.get("tag")) if isinstance(msg, dict) else None
            if job is None:
                continue
            if msg.get("event") == "started":
                job.worker = {"kind": self.kind, "pid": msg.get("pid"), "worker": msg.get("worker"), "scheduler": self.address}
                self.store.set_worker(job.job_id, job.worker)
            elif msg.get("event") == "progress" and isinstance(msg.get("progress"), dict):
                self.store.record_progress(job.job_id, msg["progress"])

    #: Cancel requests made here (``cancel``) and, every local.CANCEL_SCAN seconds, in the store
    #: (by another process), passed on to the running jobs: the same rules as locally.
    _forward_cancels = LocalExecutor._forward_cancels
    _cancel_requested_in_store = LocalExecutor._cancel_requested_in_store

    def _cancel_run(self, job: _Job) -> None:
        from distributed import Event

        job.cancel_at = time.monotonic()
        try:
            Event(job.event, client=self.client).set()
        except Exception as e:  # the give-up timer still ends the job
            log.warning("could not signal the cancel of job %s: %s", job.job_id, e)
        if job.future.status == "pending" and not job.worker:
            job.future.cancel()  # not started anywhere yet: it need not start at all

    def _record(self, job: _Job) -> None:
        """Turn a finished future into the job's end state."""
        fut = job.future
        cancelling = job.cancel_at is not None
        if fut.status == "finished":
            out = fut.result()
            outcome = Outcome(**out["outcome"])
            status, reason = job_end(outcome, cancelling)
            result = dict(outcome.result)
            result["process"] = {
                "pid": out.get("pid"), "worker": out.get("worker"), "exitcode": outcome.exitcode,
                "killed": outcome.killed, "max_rss_mb": outcome.max_rss_mb, "cpu_s": outcome.cpu_s,
                "wall_s": outcome.wall_s,
            }
            self._end(job, status, reason, result)
        elif cancelling:
            self._end(job, "cancelled", "cancelled", None)
        elif fut.status == "error":
            from distributed import KilledWorker

            exc = fut.exception()
            if isinstance(exc, KilledWorker):
                reason = "the Dask workers running it died, more often than the scheduler allows"
            else:
                reason = f"the Dask task failed: {type(exc).__name__}: {exc}"
            self._end(job, "failed", reason, None)
        elif job.attempts < 2:  # lost with the scheduler connection: once more
            log.warning("job %s was lost on the cluster (%s); queued again", job.job_id, fut.status)
            self.store.requeue(job.job_id, count_attempt=True)
            self._forget(job)
        else:
            self._end(job, "failed", f"lost on the Dask cluster twice ({fut.status})", None)

    def _end(self, job: _Job, status: str, reason: str | None, result: dict | None) -> None:
        self.store.finish_job(job.job_id, status, reason, result)
        log.info("job %s: %s%s", job.job_id, status, f" ({reason})" if reason else "")
        self._forget(job)

    def _forget(self, job: _Job) -> None:
        self.runs.pop(job.job_id, None)
        if job.cancel_at is not None:
            from distributed import Event

            try:
                Event(job.event, client=self.client).clear()
            except Exception:
                pass

    def _shutdown(self) -> None:
        """Stop every running task's run and put its job back in the queue."""
        for job in list(self.runs.values()):
            if self.client is not None:
                try:
                    from distributed import Event

                    Event(job.event, client=self.client).set()
                    job.future.cancel()
                except Exception:
                    pass
            self.store.requeue(job.job_id, count_attempt=False)
        self.runs.clear()
        if self.client is not None:
            try:
                self.client.unsubscribe_topic(self.topic)
            except Exception:
                pass
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()
