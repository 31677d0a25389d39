"""The client's side of runs on a Dask cluster: connecting, and the Dask pool.

Each run is one task (:func:`tiltcore.runs.worker.run_remote`) that runs
the planner in a capped, killable process on its worker, as locally.

- Progress: the task publishes its start (with the run's pid) and its
  progress reports with ``log_event`` under a topic of the pool; the
  client's subscription turns them into events.
- Cancel: each run has a distributed ``Event``; setting it makes the task
  cancel its run within a second. A task whose future is cancelled stops
  its run too.
- End: a finished task's outcome is the run's; a task that raised is a
  failed run; a future that vanished without either is a *lost* run.
"""

from __future__ import annotations

import itertools
import logging
import queue
import signal
import threading
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

from ..result import Status
from .pool import RunEvent, Task
from .process import RunOutcome
from .worker import run_remote

#: Seconds between two looks at the cluster's size.
CLUSTER_LOOK = 2.0
#: Seconds a cancelled run may take to come back before its future is dropped.
CANCEL_GIVE_UP = 10.0
#: The files of a TLS folder (README, "A closed cluster"): the authority, and one certificate and key for all.
TLS_FILES = ("ca.pem", "node.pem", "node.key")


class ClusterError(RuntimeError):
    """The Dask scheduler could not be reached."""


def tls_security(folder: str | Path) -> Any:
    """Dask security that speaks TLS only, with the certificates in ``folder``.

    The folder holds ``ca.pem`` (the authority that signed the others),
    ``node.pem`` and ``node.key`` (the certificate and key that scheduler,
    workers and clients all present); the README shows how to make them.
    """
    from distributed.security import Security

    d = Path(folder)
    missing = [name for name in TLS_FILES if not (d / name).is_file()]
    if missing:
        raise ClusterError(f"{d}: no {', '.join(missing)} in this folder (needs {', '.join(TLS_FILES)})")
    ca, cert, key = (str(d / name) for name in TLS_FILES)
    return Security(tls_ca_file=ca, tls_client_cert=cert, tls_client_key=key, tls_scheduler_cert=cert,
                    tls_scheduler_key=key, tls_worker_cert=cert, tls_worker_key=key, require_encryption=True)


def connect(address: str, workers: int = 1, *, security: Any = None, timeout: float = 30.0) -> tuple[Any, Any]:
    """A client of the scheduler at ``address``, or of a new LocalCluster for ``local``.

    Parameters
    ----------
    address : str
        ``tcp://host:port`` or ``tls://host:port`` of a scheduler, or ``local``.
    workers : int
        Worker processes (one thread each) of a LocalCluster.
    security : distributed.security.Security, optional
        From :func:`tls_security`; a LocalCluster then speaks TLS too. Without
        it, Dask's own configuration decides (and may itself ask for TLS).
    timeout : float
        Seconds to wait for the scheduler.

    Returns
    -------
    (client, cluster)
        ``cluster`` is None unless this call started it; close both when done.
    """
    from distributed import Client, LocalCluster

    if address == "local":
        # Worker processes started while SIGINT is ignored keep ignoring it, so a
        # Ctrl-C reaches only the owner, which stops the runs in order.
        old = signal.signal(signal.SIGINT, signal.SIG_IGN) if threading.current_thread() is threading.main_thread() else None
        try:
            tls = {"security": security, "protocol": "tls://"} if security is not None else {}
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address=":0", memory_limit=0, silence_logs=logging.ERROR, **tls)
        finally:
            if old is not None:
                signal.signal(signal.SIGINT, old)
        return Client(cluster, security=security, set_as_default=False), cluster
    try:
        return Client(address, timeout=timeout, security=security, set_as_default=False), None
    except (OSError, TimeoutError) as e:
        raise ClusterError(f"cannot reach the Dask scheduler at {address} ({e})") from None


@dataclass
class _Remote:
    """A run on the cluster: its future, its stop event, whether a cancel was asked."""

    key: Any
    tag: int
    future: Any
    event: str
    cancel_at: float | None = None
    started: bool = False


class DaskPool:
    """Runs on the Dask cluster behind ``client``, ``per_thread`` per worker thread at most.

    A sweep keeps two per thread in flight so workers never wait for the
    next; the service keeps one, so queued jobs stay in its own queue.
    """

    kind = "dask"

    def __init__(
        self, client: Any, *, max_mb: float | None = None, grace: float = 3.0, preload: Iterable[str] = (),
        per_thread: int = 1, address: str = "",
    ):
        self.client = client
        self.max_mb = max_mb
        self.grace = grace
        self.preload = tuple(preload)
        self.per_thread = per_thread
        self.address = address
        self.topic = f"tilt-runs-{uuid.uuid4().hex[:12]}"
        self.runs: dict[Any, _Remote] = {}
        self.threads = 0
        self.dask_workers = 0
        self._tags: dict[int, Any] = {}
        self._count = itertools.count(1)
        self._looked = 0.0
        self._news: queue.SimpleQueue = queue.SimpleQueue()
        self._flag = threading.Event()
        client.subscribe_topic(self.topic, self._on_event)
        self._look(force=True)

    def _on_event(self, event: tuple) -> None:
        """Subscription handler (on the client's event loop): pass the news on."""
        self._news.put(event[1])
        self._flag.set()

    def _look(self, force: bool = False) -> None:
        now = time.monotonic()
        if force or now - self._looked > CLUSTER_LOOK:
            self._looked = now
            threads = self.client.nthreads()
            self.threads = sum(threads.values())
            self.dask_workers = len(threads)

    def free(self) -> int:
        self._look()
        return self.per_thread * self.threads - len(self.runs)

    def submit(self, task: Task) -> None:
        tag = next(self._count)
        event = f"{self.topic}-stop-{tag}"
        fut = self.client.submit(
            run_remote, task, max_mb=self.max_mb, grace=self.grace, preload=self.preload, stop_event=event,
            topic=self.topic, tag=tag, key=f"tilt-run-{task.planner}-{tag}-{uuid.uuid4().hex[:8]}", pure=False,
        )
        fut.add_done_callback(lambda _: self._flag.set())
        self._tags[tag] = task.key
        self.runs[task.key] = _Remote(task.key, tag, fut, event)

    def cancel(self, key: Any) -> None:
        run = self.runs.get(key)
        if run is None or run.cancel_at is not None:
            return
        from distributed import Event

        run.cancel_at = time.monotonic()
        try:
            Event(run.event, client=self.client).set()
        except Exception:  # the give-up timer still ends the run
            logging.getLogger("tilt.runs").warning("could not signal the cancel of run %s", key)
        if run.future.status == "pending" and not run.started:
            run.future.cancel()  # not started anywhere yet: it need not start at all

    def keys(self) -> list:
        return list(self.runs)

    def wake(self) -> None:
        self._flag.set()

    def events(self, timeout: float) -> list[RunEvent]:
        self._flag.wait(timeout)
        self._flag.clear()
        news: list[RunEvent] = []
        while True:
            try:
                msg = self._news.get_nowait()
            except queue.Empty:
                break
            key = self._tags.get(msg.get("tag")) if isinstance(msg, dict) else None
            run = self.runs.get(key)
            if run is None:
                continue
            if msg.get("event") == "started":
                run.started = True
                where = {"kind": self.kind, "pid": msg.get("pid"), "worker": msg.get("worker"), "scheduler": self.address}
                news.append(RunEvent("started", key, where=where))
            elif msg.get("event") == "progress" and isinstance(msg.get("progress"), dict):
                news.append(RunEvent("progress", key, progress=msg["progress"]))
        now = time.monotonic()
        for key, run in list(self.runs.items()):
            if run.future.done():
                news.append(self._ended(run))
            elif run.cancel_at is not None and now > run.cancel_at + CANCEL_GIVE_UP:
                run.future.cancel()
                reason = "cancelled; the cluster did not answer, the task was dropped"
                news.append(self._forget(run, RunEvent("done", key, outcome=RunOutcome.ended(Status.CANCELLED, reason))))
        return news

    def _ended(self, run: _Remote) -> RunEvent:
        """The event for a run whose future is done."""
        fut = run.future
        if fut.status == "finished":
            return self._forget(run, RunEvent("done", run.key, outcome=RunOutcome.from_dict(fut.result())))
        if run.cancel_at is not None:
            return self._forget(run, RunEvent("done", run.key, outcome=RunOutcome.ended(Status.CANCELLED, "cancelled")))
        if fut.status == "error":
            from distributed import KilledWorker

            exc = fut.exception()
            if isinstance(exc, KilledWorker):
                reason = "the Dask workers running it died, more often than the scheduler allows"
            else:
                reason = f"the Dask task failed: {type(exc).__name__}: {exc}"
            return self._forget(run, RunEvent("done", run.key, outcome=RunOutcome.ended(Status.FAILED, reason)))
        return self._forget(run, RunEvent("lost", run.key, reason=f"lost on the Dask cluster ({fut.status})"))

    def _forget(self, run: _Remote, event: RunEvent) -> RunEvent:
        self.runs.pop(run.key, None)
        self._tags.pop(run.tag, None)
        if run.cancel_at is not None:
            from distributed import Event

            try:
                Event(run.event, client=self.client).clear()
            except Exception:
                pass
        return event

    def close(self) -> None:
        from distributed import Event

        for run in self.runs.values():
            try:
                Event(run.event, client=self.client).set()
                run.future.cancel()
            except Exception:
                pass
        self.runs.clear()
        try:
            self.client.unsubscribe_topic(self.topic)
        except Exception:
            pass

    def stats(self) -> dict:
        return {"scheduler": self.address, "workers": self.threads, "dask_workers": self.dask_workers,
                "running": len(self.runs), "ready": self.client.status == "running" and self.threads > 0}
