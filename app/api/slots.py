"""Room for requests that work hard without a job behind them: at most a few at once, 429 beyond."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager

from ..errors import ApiError


class Slots:
    """``count`` requests of one kind at once; one more waits ``wait`` seconds for room, then gets
    429 naming ``field``, saying ``problem`` and asking to retry in ``retry`` seconds."""

    def __init__(self, count: int, wait: float, field: str, problem: str, retry: int = 5):
        self.count, self.wait, self.field, self.problem, self.retry = count, wait, field, problem, retry
        self._free = threading.BoundedSemaphore(count)

    @contextmanager
    def held(self) -> Iterator[None]:
        """One of the slots for the body of the ``with``, or ApiError 429."""
        got = self._free.acquire(timeout=self.wait) if self.wait > 0 else self._free.acquire(blocking=False)
        if not got:
            raise ApiError(429, self.field, f"{self.problem}; retry in {self.retry} s", headers={"Retry-After": str(self.retry)})
        try:
            yield
        finally:
            self._free.release()
