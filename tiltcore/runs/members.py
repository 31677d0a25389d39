"""A portfolio's members as runs on a Dask cluster: the run layer's side of ``auto --dask``.

The planners decide which members run and pick the answer
(tiltcore.planners.members); this module only gives them a runner whose
members are runs of a :class:`~tiltcore.runs.cluster.DaskPool`, each in a
capped, killable process on a worker. Importing it (``tiltcore.runs``
does) tells the planners how to reach a cluster.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager

from ..model import Instance
from ..planners.members import VARIANTS, Run, provide_cluster
from ..result import Result, Status
from .pool import Task

#: The time limit of a member run on a pool when the solve has none (a pool run needs one).
NO_DEADLINE = 7 * 24 * 3600.0


class Pooled:
    """Members as runs of a pool of the run layer (a Dask cluster's workers)."""

    def __init__(self, instance: Instance, options: dict, pool):
        self.instance, self.options, self.pool = instance, options, pool
        self.running: dict[int, str] = {}
        self.started: dict[int, float] = {}

    def room(self) -> int:
        return self.pool.free()

    def start(self, k: int, label: str, nodes: int | None, timeout: float | None) -> None:
        name, _, variant = label.partition(":")
        options = {**VARIANTS.get(variant, {}), **self.options}
        self.pool.submit(Task(k, self.instance, name, NO_DEADLINE if timeout is None else timeout, options, nodes))
        self.running[k] = label
        self.started[k] = time.perf_counter()  # report

    def wait(self, timeout: float) -> list[tuple[int, Run]]:
        out = []
        for event in self.pool.events(timeout):
            if event.kind not in ("done", "lost") or event.key not in self.running:
                continue
            label = self.running.pop(event.key)
            d = event.outcome.result if event.kind == "done" and event.outcome is not None else {}
            result = Result.from_dict(d) if d else Result(Status.FAILED, reason=event.reason or "the run was lost")
            seconds = time.perf_counter() - self.started.pop(event.key)  # report
            out.append((event.key, Run(label, result, int(d.get("nodes") or 0), seconds, {"capped": bool(d.get("capped"))})))
        return out

    def stop(self, k: int) -> Run:
        self.pool.cancel(k)
        label = self.running.pop(k)
        return Run(label, Result(Status.CANCELLED, reason="stopped"), 0, time.perf_counter() - self.started.pop(k))  # report


@contextmanager
def cluster_members(address: str, security: str | None, workers: int, max_mb: float, instance: Instance,
                    options: dict) -> Iterator[Pooled]:
    """Members on the Dask scheduler at ``address`` (``local``: a LocalCluster of ``workers``), over
    TLS with the certificates in the folder ``security`` if given."""
    from .cluster import DaskPool, connect, tls_security

    client, cluster = connect(address, workers, security=tls_security(security) if security else None)
    pool = DaskPool(client, max_mb=max_mb)
    try:
        yield Pooled(instance, options, pool)
    finally:
        pool.close()
        client.close()
        if cluster is not None:
            cluster.close()


provide_cluster(cluster_members)
