"""The Dask executor: the service's jobs run on a Dask cluster (TILT_DASK_SCHEDULER).

Each job is one task on the cluster (:class:`tiltcore.runs.cluster.DaskPool`),
which runs the planner in a capped, killable process on its worker, as
locally; claiming, progress, cancels and results go through the same
dispatcher as local jobs. An ``auto`` job's members are tasks on the
cluster as well, submitted by the job's own run. A job lost with the
scheduler's connection is queued once more. ``TILT_DASK_SCHEDULER=local`` starts a LocalCluster of
``TILT_WORKERS`` worker processes inside the service, for trying this out
on one machine. ``TILT_DASK_SECURITY`` names a folder of TLS certificates
(:func:`tiltcore.runs.cluster.tls_security`): the service then speaks TLS
only, to its own LocalCluster too.
"""

from __future__ import annotations

from typing import Any

from tiltcore.runs.cluster import DaskPool, connect, tls_security

from ..settings import Settings
from ..store import Store
from .dispatcher import Dispatcher

#: Seconds one attempt to reach the scheduler may take.
CONNECT_TIMEOUT = 10.0


class DaskExecutor(Dispatcher):
    """Runs the service's jobs on the Dask cluster at ``settings.dask_scheduler``."""

    kind = "dask"

    def __init__(self, settings: Settings, store: Store, tick: float = 0.1):
        super().__init__(store, tick)
        self.settings = settings
        self.address = settings.dask_scheduler or "local"
        self.client: Any = None
        self.cluster: Any = None

    def make_pool(self) -> DaskPool:
        s = self.settings
        security = tls_security(s.dask_security) if s.dask_security else None
        self.client, self.cluster = connect(self.address, s.workers, security=security, timeout=CONNECT_TIMEOUT)
        return DaskPool(self.client, max_mb=s.job_max_mb, grace=s.job_grace, preload=s.planner_modules,
                        per_thread=1, address=self.address)

    def task_options(self, job: dict) -> dict:
        """An ``auto`` job's members run on the cluster too (portfolio.py), as the job's own tasks."""
        options = super().task_options(job)
        if job["planner"] != "auto" or self.client is None:
            return options
        options["dask"] = self.client.scheduler.address
        if self.settings.dask_security:
            options["dask_security"] = self.settings.dask_security
        return options

    def pool_closed(self) -> None:
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def where(self) -> dict:
        return {"kind": self.kind, "scheduler": self.address}

    def describe(self) -> dict:
        return {"scheduler": self.address, "connect_failures": self.connect_failures, "last_error": self.last_error,
                "job_max_mb": self.settings.job_max_mb}
