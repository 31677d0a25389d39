"""Shared dependencies of the routes, as ``Annotated`` types.

The lifespan in :mod:`app.main` builds one :class:`Context` (settings, store,
executor, viewer links) and keeps it on ``app.state``; routes ask for it with
``ctx: Ctx``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Annotated, Any

from fastapi import Depends, Query, Request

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


@dataclass
class Context:
    """What every route may use."""

    settings: Settings
    store: Store
    executor: Executor
    links: ViewerLinks
    started: float = field(default_factory=time.time)


async def get_context(request: Request) -> Context:
    ctx = getattr(request.app.state, "ctx", None)
    if ctx is None:  # only while starting or stopping
        raise ApiError(503, "service", "the service is starting or stopping; retry in a moment")
    return ctx


Ctx = Annotated[Context, Depends(get_context)]
Offset = Annotated[int, Query(ge=0, description="items to skip")]
Limit = Annotated[int, Query(ge=1, le=500, description="items per page (at most 500)")]


def next_page(path: str, offset: int, limit: int, total: int, **params: Any) -> str | None:
    """URL of the following page, or None on the last one."""
    if offset + limit >= total:
        return None
    extra = "".join(f"&{k}={v}" for k, v in params.items() if v is not None)
    return f"{path}?offset={offset + limit}&limit={limit}{extra}"
