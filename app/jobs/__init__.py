"""Executors: where solve jobs run. Local worker processes by default.

``create_executor`` is the one place that picks an executor from the
settings; a Dask executor (``app/jobs/dask.py``, same interface as
:class:`app.jobs.base.Executor`) plugs in here when a scheduler is set.

What such an executor has to do, as :class:`LocalExecutor` does: on
``start`` call ``store.recover()``; claim jobs with ``store.claim_next()``
while it has capacity; build the instance with :func:`job_instance`; run it
where it likes (on a Dask worker, ``tiltcore.runner.run`` keeps the per-run
process, cap and deadline); pass progress dicts to ``store.record_progress``;
turn ``cancel(job_id)`` into a stop request that reaches the run; and end
every job with ``store.finish_job(job_id, *job_end(outcome), result)``. On
``stop``, put running jobs back with ``store.requeue(job_id, count_attempt=False)``.
"""

from __future__ import annotations

import logging

from ..settings import Settings
from ..store import Store
from .base import Executor, job_end, job_instance
from .local import LocalExecutor

__all__ = ["Executor", "LocalExecutor", "create_executor", "job_end", "job_instance"]

log = logging.getLogger("tilt.jobs")


def create_executor(settings: Settings, store: Store) -> Executor:
    """The executor the settings ask for: Dask if a scheduler is set and supported, else local."""
    if settings.dask_scheduler:
        try:
            from .dask import DaskExecutor  # type: ignore[import-not-found]
        except ImportError:
            log.warning("TILT_DASK_SCHEDULER is set but this version runs jobs locally only")
        else:
            return DaskExecutor(settings, store)
    return LocalExecutor(
        store, settings.workers, settings.job_max_mb, settings.job_grace, settings.job_nice,
        preload=settings.planner_modules,
    )
