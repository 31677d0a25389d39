"""Shared dependencies of the routes, as ``Annotated`` types.

The lifespan in :mod:`app.main` builds one :class:`Context` (settings, store,
executor, viewer links, the creation rate limit) and keeps it on
``app.state``; routes ask for it with ``ctx: Ctx``. Ids and paging numbers
are bounded to what the store holds (:data:`MAX_ID`); :data:`Creator` is the
caller of a route that creates (role ``write``, within the rate limit), and
:func:`answers` lists the error codes a route documents.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from typing import Annotated, Any

from fastapi import Depends, Path, Query, Request

from ..auth import Caller, need
from ..errors import ApiError
from ..jobs import Executor
from ..settings import Settings
from ..store import Store


class ViewerLinks:
    """Viewer URLs for boards and jobs: from the running viewer, or the fallback pattern."""

    def __init__(self, settings: Settings, viewer: Any = None):
        self.viewer = viewer
        host = settings.client_host
        self.base = f"http://{host}:{settings.viewer_port}/"

    def board_url(self, board_id: int) -> str:
        if self.viewer is not None and hasattr(self.viewer, "board_url"):
            try:
                return str(self.viewer.board_url(board_id))
            except Exception:  # a viewer bug must not break the API
                pass
        return f"{self.base}?board={board_id}"

    def job_url(self, job_id: int) -> str:
        if self.viewer is not None and hasattr(self.viewer, "job_url"):
            try:
                return str(self.viewer.job_url(job_id))
            except Exception:
                pass
        return f"{self.base}?job={job_id}"

    @property
    def url(self) -> str | None:
        """The viewer's own address, when one runs."""
        if self.viewer is None:
            return None
        return str(getattr(self.viewer, "url", None) or self.base)


class RateLimit:
    """Token buckets, one per caller key: ``burst`` requests at once, refilled at ``rate`` per second.

    ``rate`` 0 switches the limit off. Kept in memory: a restart forgives everyone.
    """

    #: Buckets kept before full (idle) ones are dropped.
    MAX_KEYS = 10_000

    def __init__(self, rate: float, burst: int):
        self.rate = rate
        self.burst = max(1, burst)
        self._buckets: dict[str, tuple[float, float]] = {}
        self._lock = threading.Lock()

    def take(self, key: str, now: float | None = None) -> float:
        """Spend one request of ``key``: 0 if allowed, else the seconds until one is available."""
        if self.rate <= 0:
            return 0.0
        now = time.monotonic() if now is None else now
        with self._lock:
            level, at = self._buckets.get(key, (float(self.burst), now))
            level = min(float(self.burst), level + (now - at) * self.rate)
            if level >= 1.0:
                self._buckets[key] = (level - 1.0, now)
                if len(self._buckets) > self.MAX_KEYS:
                    self._prune(now)
                return 0.0
            self._buckets[key] = (level, now)
            return (1.0 - level) / self.rate

    def _prune(self, now: float) -> None:
        full = [k for k, (level, at) in self._buckets.items() if level + (now - at) * self.rate >= self.burst]
        for k in full:
            del self._buckets[k]


@dataclass
class Context:
    """What every route may use."""

    settings: Settings
    store: Store
    executor: Executor
    links: ViewerLinks
    started: float = field(default_factory=time.time)
    creations: RateLimit | None = None

    def __post_init__(self) -> None:
        if self.creations is None:
            self.creations = RateLimit(self.settings.create_rate, self.settings.create_burst)


async def get_context(request: Request) -> Context:
    ctx = getattr(request.app.state, "ctx", None)
    if ctx is None:  # only while starting or stopping
        raise ApiError(503, "service", "the service is starting or stopping; retry in a moment")
    return ctx


#: Largest id or offset the store can hold (SQLite integers are 64-bit).
MAX_ID = 2**63 - 1

Ctx = Annotated[Context, Depends(get_context)]
Offset = Annotated[int, Query(ge=0, le=MAX_ID, description="items to skip")]
Limit = Annotated[int, Query(ge=1, le=500, description="items per page (at most 500)")]
BoardId = Annotated[int, Path(ge=1, le=MAX_ID, description="a board's id")]
JobId = Annotated[int, Path(ge=1, le=MAX_ID, description="a job's id")]


def _creating(ctx: Ctx, caller: Annotated[Caller, need("write")]) -> Caller:
    """A write caller within the rate limit on creating boards and jobs; 429 with Retry-After beyond it."""
    assert ctx.creations is not None
    if not ctx.settings.fair_use:
        return caller
    wait = ctx.creations.take(caller.key)
    if wait > 0:
        s = ctx.settings
        raise ApiError(429, "rate", f"more than {s.create_burst} boards and jobs at once or {s.create_rate:g} per second;"
                       f" retry in {math.ceil(wait)} s", headers={"Retry-After": str(max(1, math.ceil(wait)))})
    return caller


#: The caller of a route that creates something: at least ``write``, within the rate limit.
Creator = Annotated[Caller, Depends(_creating)]


def next_page(path: str, offset: int, limit: int, total: int, **params: Any) -> str | None:
    """URL of the following page, or None on the last one."""
    if offset + limit >= total:
        return None
    extra = "".join(f"&{k}={v}" for k, v in params.items() if v is not None)
    return f"{path}?offset={offset + limit}&limit={limit}{extra}"


_WHY = {
    400: "the body is not valid JSON",
    401: "no token, or one the service does not know (only when the service has tokens)",
    403: "the token's role is too low for this route",
    404: "no such board or job",
    409: "the job is in a state that does not allow this",
    413: "the request body is over the limit (see /api/health)",
    415: "the body's content type is not JSON",
    422: "a parameter or a field is missing, of the wrong type, out of range or refused by the service's checks",
    429: "over a fair-use limit: the queue, active jobs per submitter, or the rate of creating; see Retry-After",
    503: "the service is starting or stopping",
}


def answers(*codes: int) -> dict[int | str, dict[str, Any]]:
    """``responses=`` for a route: the error codes it can answer, in the Error shape, with why."""
    from ..schemas import Error

    out: dict[int | str, dict[str, Any]] = {}
    for code in (401, 403, *codes, 503):
        out[code] = {"model": Error, "description": _WHY[code]}
        if code == 429:
            out[code]["headers"] = {"Retry-After": {"description": "seconds to wait before trying again",
                                                    "schema": {"type": "integer"}}}
        if code == 401:
            out[code]["headers"] = {"WWW-Authenticate": {"description": "`Bearer`", "schema": {"type": "string"}}}
    return out
