"""The viewer's view of the service: a few calls to the REST API over HTTP.

The viewer knows the service only through ``/api``, so it runs the same next
to the service or against a remote one. Replies are read leniently (a bare
document or one wrapped in an object) to keep the two sides loosely coupled.
"""

from __future__ import annotations

from typing import Any

import httpx

from tiltcore import formats
from tiltcore.model import Instance

TERMINAL = {"solved", "infeasible", "timeout", "budget", "cancelled", "failed"}


class ServiceError(RuntimeError):
    """A call to the service that failed; the message says which and why."""


def base_url(api_url: str) -> str:
    """The service origin: ``api_url`` without a trailing ``/`` or ``/api``."""
    url = api_url.rstrip("/")
    return url[: -len("/api")] if url.endswith("/api") else url


def _detail(r: httpx.Response) -> str:
    try:
        body = r.json()
    except ValueError:
        return r.text[:200]
    if isinstance(body, dict) and "detail" in body:
        d = body["detail"]
        if isinstance(d, list):
            return "; ".join(str(x.get("msg", x)) if isinstance(x, dict) else str(x) for x in d)
        return str(d)
    return str(body)[:200]


def _instance_doc(body: Any) -> Any:
    """The instance document inside a reply (bare, or under a usual key)."""
    try:
        formats.detect(body)
        return body
    except formats.FormatError:
        pass
    if isinstance(body, dict):
        for key in ("instance", "data", "board", "document", "content"):
            inner = body.get(key)
            if isinstance(inner, dict):
                try:
                    formats.detect(inner)
                    return inner
                except formats.FormatError:
                    continue
    raise ServiceError("the service sent a board that is neither native nor reference JSON")


def _id_of(body: Any, location: str | None) -> str:
    if isinstance(body, dict):
        for key in ("id", "board_id", "job_id"):
            if body.get(key) is not None:
                return str(body[key])
    if location:
        return location.rstrip("/").rsplit("/", 1)[-1]
    raise ServiceError("the service did not say the id of what it created")


def _items(body: Any, *keys: str) -> list:
    if isinstance(body, list):
        return body
    if isinstance(body, dict):
        for key in (*keys, "items", "results", "data"):
            if isinstance(body.get(key), list):
                return body[key]
    return []


class ServiceClient:
    """Synchronous calls to the tilt service (safe to share between threads)."""

    def __init__(self, api_url: str, timeout: float = 15.0):
        self.base = base_url(api_url)
        self.http = httpx.Client(base_url=self.base + "/api", timeout=timeout)

    def close(self) -> None:
        self.http.close()

    def _get(self, path: str, **params: Any) -> Any:
        try:
            r = self.http.get(path, params=params or None)
        except httpx.HTTPError as e:
            raise ServiceError(f"GET /api{path}: {e}") from None
        if r.status_code >= 400:
            raise ServiceError(f"GET /api{path}: {r.status_code} {_detail(r)}")
        return r.json()

    def _post(self, path: str, body: Any = None) -> httpx.Response:
        try:
            r = self.http.post(path, json=body)
        except httpx.HTTPError as e:
            raise ServiceError(f"POST /api{path}: {e}") from None
        if r.status_code >= 400:
            raise ServiceError(f"POST /api{path}: {r.status_code} {_detail(r)}")
        return r

    # -- boards -----------------------------------------------------------------
    def board(self, board_id: str) -> tuple[Instance, dict]:
        """The board's instance and the service's record of it."""
        body = self._get(f"/boards/{board_id}", format="native")
        try:
            inst = formats.from_data(_instance_doc(body))
        except formats.FormatError as e:
            raise ServiceError(f"board {board_id}: {e}") from None
        return inst, body if isinstance(body, dict) else {}

    def boards(self, most: int = 500) -> list[dict]:
        """The newest ``most`` boards the service holds, oldest first."""
        body = self._get("/boards", limit=most)
        total = body.get("total") if isinstance(body, dict) else None
        if isinstance(total, int) and total > most:  # the list is paged oldest first
            body = self._get("/boards", limit=most, offset=total - most)
        return [b for b in _items(body, "boards") if isinstance(b, dict)]

    def create_board(self, instance: Instance) -> str:
        """Store an instance as a new board; its id."""
        r = self._post("/boards", formats.to_native(instance))
        return _id_of(r.json() if r.content else None, r.headers.get("location"))

    # -- jobs ----------------------------------------------------------------------
    def job(self, job_id: str) -> dict:
        return self._get(f"/jobs/{job_id}")

    def submit(self, board_id: str, planner: str, timeout_s: float, options: dict | None = None,
               extra: dict | None = None) -> str:
        """Submit a solve job; its id."""
        body = {"board_id": _maybe_int(board_id), "planner": planner, "timeout_s": timeout_s,
                "options": options or {}, **(extra or {})}
        r = self._post("/jobs", body)
        return _id_of(r.json() if r.content else None, r.headers.get("location"))

    def cancel(self, job_id: str) -> None:
        self._post(f"/jobs/{job_id}/cancel")

    def solution(self, job_id: str) -> dict:
        """``moves``, ``length`` and ``verified`` of a solved job."""
        return self._get(f"/jobs/{job_id}/solution")

    def planners(self) -> tuple[list[str], str | None]:
        """Planner names the service offers, and its default one."""
        body = self._get("/planners")
        out = []
        for p in _items(body, "planners"):
            if isinstance(p, str):
                out.append(p)
            elif isinstance(p, dict) and p.get("name"):
                out.append(str(p["name"]))
        default = body.get("default") if isinstance(body, dict) else None
        return out, (str(default) if default else None)


def _maybe_int(value: str) -> int | str:
    try:
        return int(value)
    except (TypeError, ValueError):
        return value


def job_board_id(job: dict) -> str:
    """The board a job record refers to."""
    for key in ("board_id", "board"):
        v = job.get(key)
        if isinstance(v, dict) and v.get("id") is not None:
            return str(v["id"])
        if v is not None and not isinstance(v, dict):
            return str(v)
    raise ServiceError("the job does not name its board")
