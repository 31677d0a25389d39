"""How the client reports a refused call: :class:`ServiceError` and :func:`error_of`.

Every other module of the client raises these, so they sit in a module of
their own that depends on nothing else in the package.
"""

from __future__ import annotations

import json

import httpx


class ServiceError(Exception):
    """The service refused a call (or could not be reached: ``status`` 0).

    Attributes
    ----------
    status : int
        The HTTP status code (0 when no answer came).
    field, problem : str
        Where the problem is and what it is, as the service said.
    errors : list of dict
        Every problem the service listed (``field`` and ``problem`` each).
    retry_after : float or None
        Seconds the service asked to wait (429 answers).
    """

    def __init__(self, status: int, field: str, problem: str, errors: list[dict] | None = None,
                 retry_after: float | None = None, request: str = ""):
        self.status = status
        self.field = field
        self.problem = problem
        self.errors = errors if errors is not None else [{"field": field, "problem": problem}]
        self.retry_after = retry_after
        self.request = request
        where = f"{request}: " if request else ""
        super().__init__(f"{where}{status or 'no answer'} {field}: {problem}")


def error_of(r: httpx.Response, label: str = "") -> ServiceError:
    """The service's error answer as a :class:`ServiceError` (any body shape)."""
    try:
        body = r.json()
    except ValueError:
        body = None
    retry = r.headers.get("retry-after")
    try:
        retry_after = float(retry) if retry is not None else None
    except ValueError:
        retry_after = None
    if isinstance(body, dict) and isinstance(body.get("field"), str) and isinstance(body.get("problem"), str):
        return ServiceError(r.status_code, body["field"], body["problem"], body.get("errors"), retry_after, label)
    text = (json.dumps(body) if body is not None else r.text)[:300] or r.reason_phrase
    return ServiceError(r.status_code, "response", text, None, retry_after, label)
