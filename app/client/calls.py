"""The service's calls, each written once as a generator of requests.

A call yields :class:`_Request` objects and is sent back the responses; it
never touches a network itself, so :class:`~app.client.clients.Client` and
:class:`~app.client.clients.AsyncClient` drive the same code, one blocking
and one with ``await``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Generator, Mapping, Sequence

import httpx

from .errors import ServiceError
from .models import Board, Frame, Frames, Job, Page, Plan, Solution, T, _build


@dataclass
class _Request:
    method: str
    path: str
    params: dict | None = None
    json: Any = None
    content: bytes | None = None
    ok: tuple[int, ...] = (200,)

    @property
    def label(self) -> str:
        return f"{self.method} {self.path}"


Op = Generator[_Request, httpx.Response, T]


def _board_body(source: Any, generate: Mapping[str, Any] | None, name: str | None) -> _Request:
    if generate is not None:
        if source is not None:
            raise ValueError("give an instance or generator parameters, not both")
        body: dict = {"generate": dict(generate)}
        if name is not None:
            body["name"] = name
        return _Request("POST", "/api/boards", json=body, ok=(201,))
    if source is None:
        raise ValueError("give an instance (a file path, a dict or an Instance) or generate={...}")
    if isinstance(source, (str, os.PathLike)):
        return _Request("POST", "/api/boards", content=Path(source).read_bytes(), ok=(201,))
    if isinstance(source, Mapping):
        return _Request("POST", "/api/boards", json=dict(source), ok=(201,))
    if hasattr(source, "board") and hasattr(source, "tiles"):  # a tiltcore Instance
        from tiltcore import formats

        return _Request("POST", "/api/boards", json=formats.to_native(source), ok=(201,))
    raise TypeError(f"cannot make a board of a {type(source).__name__}")


def _page(body: dict, cls: type) -> Page:
    """A listing's page, its items made ``cls``."""
    return Page([_build(cls, b) for b in body["items"]], body["total"], body["offset"], body["limit"], body.get("next"))


def _frames_of(body: dict) -> Frames:
    return _build(Frames, {**body, "frames": [_build(Frame, f) for f in body.get("frames", [])]})


class _Calls:
    """The calls of the service, each a generator: it yields requests and gets their responses."""

    def _health(self) -> Op[dict]:
        """The service's health: database, workers, queue, limits, whether tokens are needed."""
        r = yield _Request("GET", "/api/health", ok=(200, 503))
        return r.json()

    def _planners(self) -> Op[dict]:
        """The planners the service runs and its default one."""
        r = yield _Request("GET", "/api/planners")
        return r.json()

    def _create_board(self, source: Any = None, *, generate: Mapping[str, Any] | None = None,
                      name: str | None = None) -> Op[Board]:
        """A new board from a file path, a dict (either format) or an Instance, or ``generate={...}`` parameters."""
        r = yield _board_body(source, generate, name)
        return _build(Board, r.json())

    def _board(self, board_id: int, format: str = "native") -> Op[Board]:
        """One board with its ``instance`` document (``format`` native or reference)."""
        r = yield _Request("GET", f"/api/boards/{int(board_id)}", params={"format": format})
        return _build(Board, r.json())

    def _boards(self, offset: int = 0, limit: int = 50) -> Op[Page]:
        """One page of boards, oldest first."""
        r = yield _Request("GET", "/api/boards", params={"offset": offset, "limit": limit})
        return _page(r.json(), Board)

    def _delete_board(self, board_id: int) -> Op[None]:
        """Delete a board, its jobs and its plans (role admin)."""
        yield _Request("DELETE", f"/api/boards/{int(board_id)}", ok=(204,))
        return None

    def _records(self, closed: bool | None = None, offset: int = 0, limit: int = 50) -> Op[Page]:
        """One page of boards with their best length, lower bound and ``closed``; ``closed`` filters."""
        params: dict = {"offset": offset, "limit": limit}
        if closed is not None:
            params["closed"] = "true" if closed else "false"
        r = yield _Request("GET", "/api/records", params=params)
        return _page(r.json(), Board)

    def _upload_plan(self, board_id: int, moves: str, name: str | None = None, source: str = "upload") -> Op[Plan]:
        """Keep a plan of a board (a move script); the service replays it and refuses one that does not assemble.

        Steps already kept for the board give the plan kept then.
        """
        body: dict = {"moves": moves, "source": source, **({"name": name} if name is not None else {})}
        r = yield _Request("POST", f"/api/boards/{int(board_id)}/plans", json=body, ok=(200, 201))
        return _build(Plan, r.json())

    def _plans(self, board_id: int, offset: int = 0, limit: int = 50) -> Op[Page]:
        """One page of a board's plans, shortest first (without their moves: :meth:`plan` has them)."""
        r = yield _Request("GET", f"/api/boards/{int(board_id)}/plans", params={"offset": offset, "limit": limit})
        return _page(r.json(), Plan)

    def _plan(self, board_id: int, plan_id: int) -> Op[Plan]:
        """One plan of a board, with its moves."""
        r = yield _Request("GET", f"/api/boards/{int(board_id)}/plans/{int(plan_id)}")
        return _build(Plan, r.json())

    def _simulate(self, board_id: int, moves: str, mode: str = "step", tiles: Sequence | None = None) -> Op[Frames]:
        """Play ``moves`` (``mode`` step or tilt) on a board, from ``tiles`` if given; every frame."""
        body: dict = {"moves": moves, "mode": mode}
        if tiles is not None:
            body["tiles"] = [list(c) for c in tiles]
        r = yield _Request("POST", f"/api/boards/{int(board_id)}/simulate", json=body)
        return _frames_of(r.json())

    def _submit(self, board_id: int, planner: str | None = None, timeout_s: float | None = None,
                options: Mapping[str, Any] | None = None, tiles: Sequence | None = None,
                max_nodes: int | None = None) -> Op[Job]:
        """Submit a solve job (202); the job as queued."""
        body: dict = {"board_id": int(board_id)}
        for key, value in (("planner", planner), ("timeout_s", timeout_s), ("max_nodes", max_nodes)):
            if value is not None:
                body[key] = value
        if options:
            body["options"] = dict(options)
        if tiles is not None:
            body["tiles"] = [list(c) for c in tiles]
        r = yield _Request("POST", "/api/jobs", json=body, ok=(202,))
        return _build(Job, r.json())

    def _job(self, job_id: int) -> Op[Job]:
        """A job: status, live progress, result summary."""
        r = yield _Request("GET", f"/api/jobs/{int(job_id)}")
        return _build(Job, r.json())

    def _jobs(self, board_id: int | None = None, status: str | Sequence[str] | None = None, offset: int = 0,
              limit: int = 50) -> Op[Page]:
        """One page of jobs, filtered by board and one or more statuses."""
        params: dict = {"offset": offset, "limit": limit}
        if board_id is not None:
            params["board_id"] = int(board_id)
        if status is not None:
            params["status"] = [status] if isinstance(status, str) else list(status)
        r = yield _Request("GET", "/api/jobs", params=params)
        return _page(r.json(), Job)

    def _cancel(self, job_id: int) -> Op[Job]:
        """Cancel a queued or running job; the job after the request."""
        r = yield _Request("POST", f"/api/jobs/{int(job_id)}/cancel", ok=(200, 202))
        return _build(Job, r.json())

    def _solution(self, job_id: int) -> Op[Solution]:
        """The verified plan of a solved job (409 as ServiceError otherwise)."""
        r = yield _Request("GET", f"/api/jobs/{int(job_id)}/solution")
        return _build(Solution, r.json())

    def _frames(self, job_id: int, offset: int = 0, limit: int | None = None) -> Op[Frames]:
        """Every frame from ``offset`` on (``limit`` at most), fetched page by page as the service allows."""
        got: list[Frame] = []
        page_size: int | None = None
        while True:
            params: dict = {"offset": offset + len(got)}
            if limit is not None:
                params["limit"] = limit - len(got)
            elif page_size is not None:
                params["limit"] = page_size
            try:
                r = yield _Request("GET", f"/api/jobs/{int(job_id)}/frames", params=params)
            except ServiceError as e:
                most = _most(e)
                if most is None or page_size is not None:
                    raise
                page_size = most
                continue
            page = _frames_of(r.json())
            got.extend(page.frames)
            if not page.frames or offset + len(got) >= page.total or (limit is not None and len(got) >= limit):
                return Frames(page.moves, got, offset, page.total, page.job_id, page.board_id, raw=page.raw)


def _most(e: ServiceError) -> int | None:
    """N of the service's "fetch at most N at a time" refusal of an unpaged frames call."""
    if e.status != 422 or e.field != "limit" or "at most " not in e.problem:
        return None
    try:
        return int(e.problem.rsplit("at most ", 1)[1].split()[0])
    except ValueError:
        return None

