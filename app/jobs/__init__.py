"""Executors: where solve jobs run. Local worker processes by default, a Dask cluster when one is set.

Both are a :class:`~app.jobs.dispatcher.Dispatcher` (claim queued jobs
while a slot is free, write progress, forward cancels, record one end per
job) over a pool of :mod:`tiltcore.runs`; they differ only in the pool.
``create_executor`` is the one place that picks one from the settings.
"""

from __future__ import annotations

from tiltcore.runs import Launcher

from ..settings import Settings
from ..store import Store
from .base import Executor, job_end, job_instance
from .dask import DaskExecutor
from .dispatcher import Dispatcher
from .local import LocalExecutor

__all__ = ["DaskExecutor", "Dispatcher", "Executor", "LocalExecutor", "create_executor", "job_end", "job_instance"]


def create_executor(settings: Settings, store: Store, launcher: Launcher | None = None) -> Executor:
    """The executor the settings ask for: Dask if a scheduler is set, else local processes.

    ``launcher``: one to fork the local runs from (see :func:`app.main.create_app`).
    """
    if settings.dask_scheduler:
        return DaskExecutor(settings, store)
    return LocalExecutor(
        store, settings.workers, settings.job_max_mb, settings.job_grace, settings.job_nice,
        preload=settings.planner_modules, warm=settings.job_warm, launcher=launcher,
    )
