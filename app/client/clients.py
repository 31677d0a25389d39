"""The two clients, :class:`Client` and :class:`AsyncClient`: the calls driven over httpx.

Each class sends the requests the generators of :mod:`.calls` yield, turns
refusals into :class:`~app.client.errors.ServiceError` and adds ``wait``,
which follows a job's event stream or polls it. Both live in one module
because they are twins that must change together.
"""

from __future__ import annotations

import asyncio
import functools
import json
import os
import time
from typing import Any, Callable

import httpx

from .calls import Op, _Calls, _Request
from .errors import ServiceError, error_of
from .events import _asse, _sse
from .models import Job, T, _build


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


def _headers(token: str | None) -> dict[str, str]:
    token = token if token is not None else os.environ.get("TILT_TOKEN") or None
    headers = {"Accept": "application/json", "Content-Type": "application/json"}
    if token:
        headers["Authorization"] = f"Bearer {token}"
    return headers


def _base(url: str) -> str:
    url = url.rstrip("/")
    return url[: -len("/api")] if url.endswith("/api") else url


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
    records = _sync("records")
    upload_plan = _sync("upload_plan")
    plans = _sync("plans")
    plan = _sync("plan")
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
    records = _async("records")
    upload_plan = _async("upload_plan")
    plans = _async("plans")
    plan = _async("plan")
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
