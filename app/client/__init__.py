"""A Python client of the tilt service, on httpx: :class:`Client` (sync) and :class:`AsyncClient`.

::

    from app.client import Client

    with Client("http://127.0.0.1:8000", token="...") as tilt:
        board = tilt.create_board("inst.json")
        job = tilt.wait(tilt.submit(board.id, planner="ggd", timeout_s=10).id)
        print(job.status, tilt.solution(job.id).moves if job.status == "solved" else "")

Every call the service refuses raises :class:`ServiceError` with the
service's ``status``, ``field`` and ``problem``; a service that cannot be
reached raises it with status 0. Both classes offer the same calls (the async
ones are coroutines); each call is written once, as a generator of requests,
and driven by either transport.

The package is split by concern, and everything public is importable from
here:

- :mod:`.errors`: :class:`ServiceError` and :func:`error_of`;
- :mod:`.models`: the typed results (:class:`Board`, :class:`Job`, :class:`Plan`, ...) and :data:`FINAL`;
- :mod:`.calls`: every call, written once as a generator of requests;
- :mod:`.events`: reading a job's server-sent event stream;
- :mod:`.clients`: :class:`Client` and :class:`AsyncClient`, which send the requests.
"""

from __future__ import annotations

from .clients import AsyncClient, Client
from .errors import ServiceError, error_of
from .models import FINAL, Board, Frame, Frames, Job, Page, Plan, Solution

__all__ = ["Client", "AsyncClient", "ServiceError", "Board", "Job", "Plan", "Solution", "Frame", "Frames", "Page",
           "FINAL"]
