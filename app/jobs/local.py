"""The local executor: jobs in child processes of this machine, a few at a time."""

from __future__ import annotations

from tiltcore.runs import Launcher, LocalPool

from ..store import Store
from .dispatcher import Dispatcher


class LocalExecutor(Dispatcher):
    """Runs up to ``workers`` jobs at once, each in its own capped process (forked from ``launcher`` if given)."""

    kind = "local"

    def __init__(
        self, store: Store, workers: int, job_max_mb: float | None, grace: float, nice: int,
        preload: tuple[str, ...] = (), tick: float = 0.05, warm: bool = True, launcher: Launcher | None = None,
    ):
        super().__init__(store, tick)
        self.workers = workers
        self.job_max_mb = job_max_mb
        self.grace = grace
        self.nice = nice
        self.preload = preload
        self.warm = warm
        self.launcher = launcher

    def make_pool(self) -> LocalPool:
        return LocalPool(self.workers, max_mb=self.job_max_mb, grace=self.grace, nice=self.nice, preload=self.preload,
                         warm=self.warm, launcher=self.launcher)

    def describe(self) -> dict:
        return {"workers": self.workers, "job_max_mb": self.job_max_mb}
