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
"""

from __future__ import annotations

import asyncio
import functools
import json
import os
import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, AsyncIterator, Callable, Generator, Iterator, Mapping, Sequence, TypeVar

import httpx

from tiltcore.result import JOB_ENDS

__all__ = ["Client", "AsyncClient", "ServiceError", "Board", "Job", "Solution", "Frame", "Frames", "Page",
           "FINAL"]

#: Job states that never change again.
FINAL = frozenset(str(s) for s in JOB_ENDS)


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


# -- typed results -------------------------------------------------------------------------

T = TypeVar("T")


def _build(cls: type[T], data: Mapping[str, Any]) -> T:
    """A dataclass from a reply: known fields taken, the rest kept in ``raw``."""
    names = {f.name for f in fields(cls)}  # type: ignore[arg-type]
    values = {k: v for k, v in data.items() if k in names}
    return cls(**values, raw=dict(data))  # type: ignore[call-arg]


@dataclass
class Board:
    """A board the service holds; ``instance`` is filled by :meth:`Client.board` only."""

    id: int
    name: str | None = None
    width: int = 0
    height: int = 0
    tiles: int = 0
    target_size: int = 0
    has_seed: bool = False
    source: str = ""
    generator: dict | None = None
    created: float = 0.0
    viewer_url: str = ""
    links: dict = field(default_factory=dict)
    instance: dict | None = None
    raw: dict = field(default_factory=dict, repr=False)


@dataclass
class Job:
    """A solve job: its state, live progress and (once ended) result summary."""

    id: int
    board_id: int
    planner: str = ""
    timeout_s: float = 0.0
    status: str = "queued"
    reason: str | None = None
    token_name: str | None = None
    attempts: int = 0
    queue_position: int | None = None
    created: float = 0.0
    started: float | None = None
    finished: float | None = None
    progress: dict | None = None
    result: dict | None = None
    tiles: list | None = None
    viewer_url: str = ""
    links: dict = field(default_factory=dict)
    raw: dict = field(default_factory=dict, repr=False)

    @property
    def done(self) -> bool:
        """True once the job has ended (in any final state)."""
        return self.status in FINAL


@dataclass
class Solution:
    """The plan of a solved job: ``moves`` over NESW, replayed and ``verified`` by the service."""

    job_id: int
    board_id: int
    planner: str
    moves: str
    length: int
    verified: bool
    tiles: list | None = None
    raw: dict = field(default_factory=dict, repr=False)


@dataclass
class Frame:
    """One configuration of a plan: tile positions (board order), bonded groups, whether it is assembled."""

    move: str | None
    tiles: list
    polyominoes: list
    moved: bool
    assembled: bool
    raw: dict = field(default_factory=dict, repr=False)


@dataclass
class Frames:
    """Frames of a job's plan (or of a simulation), from ``offset`` on."""

    moves: str
    frames: list[Frame]
    offset: int = 0
    total: int = 0
    job_id: int | None = None
    board_id: int | None = None
    assembled: bool | None = None
    raw: dict = field(default_factory=dict, repr=False)


@dataclass
class Page:
    """One page of a listing; ``next`` is the path of the following page (None on the last)."""

    items: list
    total: int
    offset: int
    limit: int
    next: str | None = None


# -- requests, written once ------------------------------------------------------------------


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
        body = r.json()
        return Page([_build(Board, b) for b in body["items"]], body["total"], body["offset"], body["limit"],
                    body.get("next"))

    def _delete_board(self, board_id: int) -> Op[None]:
        """Delete a board and its jobs (role admin)."""
        yield _Request("DELETE", f"/api/boards/{int(board_id)}", ok=(204,))
        return None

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
        body = r.json()
        return Page([_build(Job, j) for j in body["items"]], body["total"], body["offset"], body["limit"],
                    body.get("next"))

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


def _sync(name: str) -> Callable[..., Any]:
    gen = getattr(_Calls, "_" + name)

    @functools.wraps(gen)
    def call(self: "Client", *args: Any, **kwargs: Any) -> Any:
        return self._drive(gen(self, *args, **kwargs))

    call.__name__ = call.__qualname__ = name
    return call


def _async(name: str) -> Callable[..., Any]:
    gen = getattr(_Calls, "_" + name)

    @functools.wraps(gen)
    async def call(self: "AsyncClient", *args: Any, **kwargs: Any) -> Any:
        return await self._drive(gen(self, *args, **kwargs))

    call.__name__ = call.__qualname__ = name
    return call


_CALLS = ("health", "planners", "create_board", "board", "boards", "delete_board", "simulate", "submit", "job",
          "jobs", "cancel", "solution", "frames")


def _headers(token: str | None) -> dict[str, str]:
    token = token if token is not None else os.environ.get("TILT_TOKEN") or None
    headers = {"Accept": "application/json", "Content-Type": "application/json"}
    if token:
        headers["Authorization"] = f"Bearer {token}"
    return headers


def _base(url: str) -> str:
    url = url.rstrip("/")
    return url[: -len("/api")] if url.endswith("/api") else url


def _sse(lines: Iterator[str]) -> Iterator[tuple[str, str]]:
    """(event, data) pairs of a server-sent event stream, given its lines."""
    event, data = "message", []
    for line in lines:
        if line == "":
            if data:
                yield event, "\n".join(data)
            event, data = "message", []
        elif line.startswith(":"):
            continue
        else:
            key, _, value = line.partition(":")
            value = value[1:] if value.startswith(" ") else value
            if key == "event":
                event = value
            elif key == "data":
                data.append(value)


class Client(_Calls):
    """Synchronous client of the tilt service.

    Parameters
    ----------
    url : str
        The service's origin, e.g. ``http://127.0.0.1:8000`` (a trailing ``/api`` is fine).
    token : str, optional
        An access token (default: the ``TILT_TOKEN`` environment variable, if set).
    timeout : float
        Seconds to wait for one answer.
    transport : httpx.BaseTransport, optional
        For tests: an in-process transport instead of the network.
    """

    def __init__(self, url: str, token: str | None = None, timeout: float = 30.0,
                 transport: httpx.BaseTransport | None = None):
        self.url = _base(url)
        self.http = httpx.Client(base_url=self.url, headers=_headers(token), timeout=timeout, transport=transport)

    def close(self) -> None:
        self.http.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def _send(self, req: _Request) -> httpx.Response:
        try:
            r = self.http.request(req.method, req.path, params=req.params, json=req.json, content=req.content)
        except httpx.HTTPError as e:
            raise ServiceError(0, "connection", f"{type(e).__name__}: {e}", request=req.label) from None
        if r.status_code not in req.ok:
            raise error_of(r, req.label)
        return r

    def _drive(self, gen: Op[T]) -> T:
        try:
            req = next(gen)
            while True:
                try:
                    r = self._send(req)
                except ServiceError as e:
                    req = gen.throw(e)
                    continue
                req = gen.send(r)
        except StopIteration as stop:
            return stop.value

    health = _sync("health")
    planners = _sync("planners")
    create_board = _sync("create_board")
    board = _sync("board")
    boards = _sync("boards")
    delete_board = _sync("delete_board")
    simulate = _sync("simulate")
    submit = _sync("submit")
    job = _sync("job")
    jobs = _sync("jobs")
    cancel = _sync("cancel")
    solution = _sync("solution")
    frames = _sync("frames")

    def wait(self, job_id: int, timeout: float | None = None, on_progress: Callable[[dict], None] | None = None,
             poll: float = 0.25) -> Job:
        """Wait until the job ends and return it; follows its events, or polls if they are not offered.

        ``on_progress`` gets each progress report; :class:`TimeoutError` after ``timeout`` seconds.
        """
        end = None if timeout is None else time.monotonic() + timeout
        try:
            return self._follow(job_id, end, on_progress)
        except _NoEvents:
            pass
        while True:
            job = self.job(job_id)
            if job.done:
                return job
            if on_progress and job.progress:
                on_progress(job.progress)
            if end is not None and time.monotonic() >= end:
                raise TimeoutError(f"job {job_id} still {job.status} after {timeout} s")
            time.sleep(poll)

    def _follow(self, job_id: int, end: float | None, on_progress: Callable[[dict], None] | None) -> Job:
        path = f"/api/jobs/{int(job_id)}/events"
        read = None if end is None else max(0.1, end - time.monotonic())
        try:
            with self.http.stream("GET", path, headers={"Accept": "text/event-stream"},
                                  timeout=httpx.Timeout(self.http.timeout.connect, read=read)) as r:
                if r.status_code != 200:
                    r.read()
                    err = error_of(r, f"GET {path}")
                    if err.status in (404, 405) and err.field == "path" or err.status == 501:
                        raise _NoEvents()
                    raise err
                for event, data in _sse(r.iter_lines()):
                    if event == "progress" and on_progress:
                        on_progress(json.loads(data))
                    elif event == "end":
                        body = json.loads(data)
                        if body.get("status") == "deleted":
                            raise ServiceError(404, "job_id", f"job {job_id} was deleted while it ran", request=f"GET {path}")
                        return _build(Job, body)
                    if end is not None and time.monotonic() >= end:
                        break
        except httpx.ReadTimeout:
            pass
        except httpx.HTTPError:  # a stream cut short: fall back to polling
            raise _NoEvents() from None
        job = self.job(job_id)
        if job.done:
            return job
        raise TimeoutError(f"job {job_id} still {job.status} after waiting")


class _NoEvents(Exception):
    """The service does not stream events (or the stream broke): poll instead."""


class AsyncClient(_Calls):
    """The asynchronous twin of :class:`Client`: the same calls, as coroutines.

    Parameters
    ----------
    url, token, timeout
        As for :class:`Client`.
    transport : httpx.AsyncBaseTransport, optional
        For tests: e.g. ``httpx.ASGITransport(app)``.
    """

    def __init__(self, url: str, token: str | None = None, timeout: float = 30.0,
                 transport: httpx.AsyncBaseTransport | None = None):
        self.url = _base(url)
        self.http = httpx.AsyncClient(base_url=self.url, headers=_headers(token), timeout=timeout, transport=transport)

    async def close(self) -> None:
        await self.http.aclose()

    async def __aenter__(self) -> "AsyncClient":
        return self

    async def __aexit__(self, *exc: Any) -> None:
        await self.close()

    async def _send(self, req: _Request) -> httpx.Response:
        try:
            r = await self.http.request(req.method, req.path, params=req.params, json=req.json, content=req.content)
        except httpx.HTTPError as e:
            raise ServiceError(0, "connection", f"{type(e).__name__}: {e}", request=req.label) from None
        if r.status_code not in req.ok:
            raise error_of(r, req.label)
        return r

    async def _drive(self, gen: Op[T]) -> T:
        try:
            req = next(gen)
            while True:
                try:
                    r = await self._send(req)
                except ServiceError as e:
                    req = gen.throw(e)
                    continue
                req = gen.send(r)
        except StopIteration as stop:
            return stop.value

    health = _async("health")
    planners = _async("planners")
    create_board = _async("create_board")
    board = _async("board")
    boards = _async("boards")
    delete_board = _async("delete_board")
    simulate = _async("simulate")
    submit = _async("submit")
    job = _async("job")
    jobs = _async("jobs")
    cancel = _async("cancel")
    solution = _async("solution")
    frames = _async("frames")

    async def wait(self, job_id: int, timeout: float | None = None,
                   on_progress: Callable[[dict], None] | None = None, poll: float = 0.25) -> Job:
        """Wait until the job ends and return it (events, else polling); see :meth:`Client.wait`."""
        end = None if timeout is None else time.monotonic() + timeout
        try:
            return await self._follow(job_id, end, on_progress)
        except _NoEvents:
            pass
        while True:
            job = await self.job(job_id)
            if job.done:
                return job
            if on_progress and job.progress:
                on_progress(job.progress)
            if end is not None and time.monotonic() >= end:
                raise TimeoutError(f"job {job_id} still {job.status} after {timeout} s")
            await asyncio.sleep(poll)

    async def _follow(self, job_id: int, end: float | None, on_progress: Callable[[dict], None] | None) -> Job:
        path = f"/api/jobs/{int(job_id)}/events"
        read = None if end is None else max(0.1, end - time.monotonic())
        try:
            async with self.http.stream("GET", path, headers={"Accept": "text/event-stream"},
                                        timeout=httpx.Timeout(self.http.timeout.connect, read=read)) as r:
                if r.status_code != 200:
                    await r.aread()
                    err = error_of(r, f"GET {path}")
                    if err.status in (404, 405) and err.field == "path" or err.status == 501:
                        raise _NoEvents()
                    raise err
                async for event, data in _asse(r.aiter_lines()):
                    if event == "progress" and on_progress:
                        on_progress(json.loads(data))
                    elif event == "end":
                        body = json.loads(data)
                        if body.get("status") == "deleted":
                            raise ServiceError(404, "job_id", f"job {job_id} was deleted while it ran", request=f"GET {path}")
                        return _build(Job, body)
                    if end is not None and time.monotonic() >= end:
                        break
        except httpx.ReadTimeout:
            pass
        except httpx.HTTPError:
            raise _NoEvents() from None
        job = await self.job(job_id)
        if job.done:
            return job
        raise TimeoutError(f"job {job_id} still {job.status} after waiting")


async def _asse(lines: AsyncIterator[str]) -> AsyncIterator[tuple[str, str]]:
    buffer: list[str] = []
    async for line in lines:
        buffer.append(line)
        if line == "":
            for pair in _sse(iter(buffer)):
                yield pair
            buffer = []
    if buffer:
        for pair in _sse(iter([*buffer, ""])):
            yield pair
