"""Running planners: each run in a process of its own, here or on a Dask cluster.

- :mod:`.process`: one run in an isolated child process (memory cap, hard
  deadline, progress, stop), forked from a warm launcher.
- :mod:`.pool`: the pool interface, the local pool and :func:`run_all`.
- :mod:`.cluster`: connecting to Dask and the Dask pool (client side).
- :mod:`.worker`: the Dask worker's side (``--preload tiltcore.runs.worker``).
- :mod:`.members`: a portfolio's members as runs on a cluster (``auto`` with
  ``dask``); importing this package tells the planners how to reach one.

``tilt bench`` and the service's job dispatcher both run planners through
this package and nothing else.
"""

from .members import cluster_members
from .pool import LocalPool, Pool, RunEvent, Task, default_max_mb, run_all
from .process import Launcher, PlannerRun, RunnerError, RunOutcome, describe_exit, load_average, run

__all__ = [
    "Launcher", "LocalPool", "PlannerRun", "Pool", "RunEvent", "RunOutcome", "RunnerError", "Task",
    "cluster_members", "default_max_mb", "describe_exit", "load_average", "run", "run_all",
]
