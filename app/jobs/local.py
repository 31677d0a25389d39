"""The local executor: jobs in child processes of this machine, a few at a time.

One dispatcher thread owns everything: it claims queued jobs from the store
while a slot is free, starts each in its own process (tiltcore.runner), writes
their progress, forwards cancel requests and records how each ended. Nothing
here runs on the event loop, and nothing the planners do can block it.
"""

from __future__ import annotations

import logging
import os
import threading
import time

from multiprocessing.connection import wait

from tiltcore.runner import Launcher, PlannerRun, RunnerError

from ..store import Store
from .base import job_end, job_instance

log = logging.getLogger("tilt.jobs")

#: Seconds between two looks at the store for cancel requests made elsewhere.
CANCEL_SCAN = 1.0
#: Seconds between two looks at the queue when nobody knocked (jobs queued by another process).
CLAIM_EVERY = 1.0


class LocalExecutor:
    """Runs up to ``workers`` jobs at once, each in its own capped process."""

    kind = "local"

    def __init__(
        self, store: Store, workers: int, job_max_mb: float | None, grace: float, nice: int,
        preload: tuple[str, ...] = (), tick: float = 0.05,
    ):
        self.store = store
        self.preload = preload
        self.workers = workers
        self.job_max_mb = job_max_mb
        self.grace = grace
        self.nice = nice
        self.tick = tick
        self.runs: dict[int, PlannerRun] = {}
        self.recovered: tuple[list[int], list[int]] = ([], [])
        self._launcher: Launcher | None = None
        self._launcher_restarts = 0
        self._cancels: set[int] = set()
        self._cancel_lock = threading.Lock()
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self._last_scan = 0.0
        self._claim = True  # look at the queue on the next step
        self._last_claim = 0.0

    # -- the API's verbs ---------------------------------------------------------------
    def start(self) -> None:
        self.recovered = self.store.recover()
        again, failed = self.recovered
        if again:
            log.warning("jobs interrupted by the last stop, queued again: %s", again)
        if failed:
            log.warning("jobs interrupted twice, marked failed: %s", failed)
        self._thread = threading.Thread(target=self._loop, name="tilt-executor", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stopping.set()
        self.notify()
        if self._thread is not None:
            self._thread.join(timeout=30)
        for fd in (self._wake_r, self._wake_w):
            try:
                os.close(fd)
            except OSError:
                pass

    def notify(self) -> None:
        try:
            os.write(self._wake_w, b"x")
        except (BlockingIOError, OSError):
            pass  # a wake-up is already pending (or we are stopping)

    def cancel(self, job_id: int) -> None:
        with self._cancel_lock:
            self._cancels.add(job_id)
        self.notify()

    def stats(self) -> dict:
        launcher = self._launcher
        return {
            "kind": self.kind,
            "workers": self.workers,
            "running": len(self.runs),
            "ready": bool(launcher is not None and launcher.ready),
            "alive": bool(self._thread is not None and self._thread.is_alive()),
            "launcher_pid": launcher.pid if launcher else None,
            "launcher_restarts": self._launcher_restarts,
            "job_max_mb": self.job_max_mb,
        }

    # -- the dispatcher thread ----------------------------------------------------------
    def _loop(self) -> None:
        # The launcher is started from this thread, which lives as long as the executor.
        self._launcher = Launcher(nice=self.nice, preload=self.preload).start()
        while not self._stopping.is_set():
            try:
                self._step()
            except Exception:  # keep dispatching whatever one job did
                log.exception("executor step failed")
                time.sleep(0.5)
        self._shutdown()

    def _step(self) -> None:
        launcher = self._launcher
        assert launcher is not None
        if not launcher.alive:
            self._launcher_died()
            return
        now = time.monotonic()
        if launcher.ready and len(self.runs) < self.workers and (self._claim or now - self._last_claim > CLAIM_EVERY):
            self._claim = False
            self._last_claim = now
            self._fill_slots()
        handles: list = [self._wake_r]
        if not launcher.ready:
            handles.append(launcher)
        _wait(list(self.runs.values()), handles, self.tick)
        if self._drain_wake():
            self._claim = True
        self._forward_cancels()
        for job_id, run in list(self.runs.items()):
            reports = run.poll()
            if reports:
                self.store.record_progress(job_id, reports[-1])
            if run.done:
                self._record(job_id, run)
                self._claim = True

    def _fill_slots(self) -> None:
        while len(self.runs) < self.workers and not self._stopping.is_set():
            job = self.store.claim_next({"kind": self.kind})
            if job is None:
                return
            try:
                inst = job_instance(self.store, job)
            except Exception as e:  # the board vanished or the start positions no longer fit
                self.store.finish_job(job["id"], "failed", f"cannot load the instance: {e}", None)
                continue
            run = PlannerRun(
                self._launcher, inst, job["planner"], job["timeout_s"], options=job["options"],
                max_nodes=job["max_nodes"], max_mb=self.job_max_mb, grace=self.grace,
            )
            try:
                run.start()
            except RunnerError as e:  # the launcher is restarting: try again shortly
                log.warning("could not start job %s: %s", job["id"], e)
                self.store.requeue(job["id"], count_attempt=False)
                return
            except Exception as e:
                log.exception("could not start job %s", job["id"])
                self.store.finish_job(job["id"], "failed", f"could not start a worker process: {e}", None)
                continue
            self.runs[job["id"]] = run
            self.store.set_worker(job["id"], {"kind": self.kind, "pid": run.pid})
            if job["cancel_requested"]:
                run.cancel()

    def _forward_cancels(self) -> None:
        with self._cancel_lock:
            ids, self._cancels = self._cancels, set()
        now = time.monotonic()
        if self.runs and now - self._last_scan > CANCEL_SCAN:
            self._last_scan = now
            ids |= self._cancel_requested_in_store()
        for job_id in ids:
            run = self.runs.get(job_id)
            if run is not None:
                run.cancel()

    def _cancel_requested_in_store(self) -> set[int]:
        ids = list(self.runs)
        rows = self.store.conn().execute(
            f"SELECT id FROM jobs WHERE cancel_requested = 1 AND id IN ({', '.join('?' * len(ids))})", ids
        ).fetchall()
        return {int(r[0]) for r in rows}

    def _record(self, job_id: int, run: PlannerRun) -> None:
        """Write the job's end state; the run is forgotten only once that is stored."""
        out = run.outcome
        assert out is not None
        status, reason = job_end(out, run.cancelling)
        result = dict(out.result)
        result["process"] = {
            "pid": run.pid, "exitcode": out.exitcode, "killed": out.killed,
            "max_rss_mb": out.max_rss_mb, "cpu_s": out.cpu_s, "wall_s": out.wall_s,
        }
        self.store.finish_job(job_id, status, reason, result)
        del self.runs[job_id]
        log.info("job %s: %s%s", job_id, status, f" ({reason})" if reason else "")

    def _launcher_died(self) -> None:
        log.error("the run launcher died; failing its %d running jobs and starting a new one", len(self.runs))
        for job_id in list(self.runs):
            del self.runs[job_id]
            self.store.finish_job(job_id, "failed", "worker launcher died", None)
        self._launcher_restarts += 1
        self._launcher = Launcher(nice=self.nice, preload=self.preload).start()
        time.sleep(min(5.0, 0.5 * self._launcher_restarts))

    def _drain_wake(self) -> bool:
        """Empty the wake-up pipe; True if someone had knocked."""
        knocked = False
        try:
            while os.read(self._wake_r, 4096):
                knocked = True
        except (BlockingIOError, OSError):
            pass
        return knocked

    def _shutdown(self) -> None:
        for job_id, run in list(self.runs.items()):
            run.kill()
            self.store.requeue(job_id, count_attempt=False)
        self.runs.clear()
        if self._launcher is not None:
            self._launcher.stop()


def _wait(runs: list[PlannerRun], extra: list, timeout: float) -> None:
    """Sleep until a run, the wake-up pipe or the launcher has news, at most ``timeout``."""
    wait([h for r in runs for h in r.handles()] + extra, timeout)
