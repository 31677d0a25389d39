"""One shape for every error answer, and the handlers that produce it.

Every 4xx names the field and the problem (``{"detail", "field", "problem",
"errors": [...]}``); validation errors of FastAPI, HTTP errors of Starlette
and our own :class:`ApiError` all come out that way. A request body larger
than the limit is refused before anything reads it.
"""

from __future__ import annotations

import json
import logging
import re
from typing import Any, Iterable

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

log = logging.getLogger("tilt.api")


class ApiError(Exception):
    """An answer other than success: status code, field, problem."""

    def __init__(self, status: int, field: str, problem: str, headers: dict[str, str] | None = None):
        super().__init__(f"{field}: {problem}")
        self.status = status
        self.field = field
        self.problem = problem
        self.headers = headers


def not_found(field: str, what: str, ident: Any) -> ApiError:
    return ApiError(404, field, f"no {what} with id {ident}")


def error_body(items: Iterable[tuple[str, str]]) -> dict:
    errors = [{"field": f, "problem": p} for f, p in items]
    if not errors:
        errors = [{"field": "request", "problem": "invalid request"}]
    first = errors[0]
    return {"detail": f"{first['field']}: {first['problem']}", "field": first["field"], "problem": first["problem"], "errors": errors}


def error_response(status: int, items: Iterable[tuple[str, str]], headers: dict[str, str] | None = None) -> JSONResponse:
    return JSONResponse(error_body(items), status_code=status, headers=headers)


def field_name(loc: Iterable[Any]) -> str:
    """``("body", "tiles", 3, "x")`` -> ``tiles[3].x``; the part of the request is dropped."""
    parts = list(loc)
    if parts and parts[0] in ("body", "query", "path", "header", "cookie"):
        where = parts.pop(0)
        if not parts:
            return where
    out = ""
    for p in parts:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += f".{p}" if out else str(p)
    return out or "request"


def _problem(err: dict, request: Request) -> str:
    kind = err.get("type", "")
    if kind == "missing":
        return "missing"
    if kind == "extra_forbidden":
        return "unknown field"
    if kind == "json_invalid":
        ctx = err.get("ctx") or {}
        return f"not valid JSON: {ctx.get('error', 'decode error')}"
    msg = str(err.get("msg", "invalid"))
    if tuple(err.get("loc", ())) == ("body",) and isinstance(err.get("input"), (bytes, str)):
        return "expected a JSON object; send JSON with Content-Type: application/json"
    value = err.get("input")
    if kind.endswith(("_type", "_parsing")) and not isinstance(value, (dict, list)) and value is not None:
        shown = json.dumps(value)[:40] if isinstance(value, (int, float, str, bool)) else repr(value)[:40]
        msg += f", got {shown}"
    return msg


async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
    errs = list(exc.errors())
    status = 400 if any(e.get("type") == "json_invalid" for e in errs) else 422
    if any(e.get("type") == "missing" and tuple(e.get("loc", ())) == ("body",) for e in errs):
        return error_response(422, [("body", "a JSON body is required")])
    items = [(field_name(e.get("loc", ())), _problem(e, request)) for e in errs]
    if status == 400:
        items = [("body", p) for f, p in items if "JSON" in p][:1]
    return error_response(status, items)


async def _api_error(request: Request, exc: ApiError) -> JSONResponse:
    return error_response(exc.status, [(exc.field, exc.problem)], exc.headers)


def allowed_methods(request: Request, fallback: str = "") -> list[str]:
    """Every method the OpenAPI document lists for this request's path, and OPTIONS.

    (A router answers 405 from the first route whose path matches, which knows
    its own method only; the document knows them all.)
    """
    table = getattr(request.app.state, "allow_table", None)
    if table is None:
        table = []
        for template, ops in request.app.openapi().get("paths", {}).items():
            pattern = re.compile("^" + re.sub(r"\\{[^/]+?\\}", "[^/]+", re.escape(template)) + "$")
            table.append((pattern, {m.upper() for m in ops if m.upper() in _ORDER}))
        request.app.state.allow_table = table
    methods: set[str] = set()
    for pattern, ops in table:
        if pattern.match(request.url.path):
            methods |= ops
    if not methods:
        methods = {m.strip() for m in fallback.split(",") if m.strip()}
    if methods:
        methods.add("OPTIONS")
    return sorted(methods, key=_ORDER.index)


_ORDER = ("GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS", "TRACE")


async def _http_error(request: Request, exc: StarletteHTTPException) -> Response:
    if exc.status_code == 405:
        allow = ", ".join(allowed_methods(request, (getattr(exc, "headers", None) or {}).get("Allow", "")))
        if request.method == "OPTIONS":  # what may be done here: the methods, no error
            return Response(status_code=204, headers={"Allow": allow})
        return error_response(405, [("method", f"{request.method} is not allowed on {request.url.path}; allowed: {allow}")],
                              {"Allow": allow})
    if exc.status_code == 404:
        items = [("path", f"no such resource: {request.url.path}")]
    else:
        items = [("request", str(exc.detail))]
    return error_response(exc.status_code, items, getattr(exc, "headers", None))


async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.exception("unexpected error on %s %s", request.method, request.url.path)
    return error_response(500, [("server", f"internal error ({type(exc).__name__}); the service log has details")])


def install(app: FastAPI) -> None:
    """Register the error handlers on ``app``."""
    app.add_exception_handler(RequestValidationError, _validation)  # type: ignore[arg-type]
    app.add_exception_handler(ApiError, _api_error)  # type: ignore[arg-type]
    app.add_exception_handler(StarletteHTTPException, _http_error)  # type: ignore[arg-type]
    app.add_exception_handler(Exception, _unexpected)


class BodyLimit:
    """ASGI middleware: refuse request bodies over ``limit`` bytes with 413.

    Checks ``Content-Length`` first, then counts what arrives (chunked
    uploads), buffering at most ``limit`` bytes before the app sees them.
    """

    def __init__(self, app: ASGIApp, limit: int):
        self.app = app
        self.limit = limit

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] in ("GET", "HEAD", "OPTIONS", "DELETE"):
            await self.app(scope, receive, send)
            return
        declared = None
        for name, value in scope.get("headers", ()):
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = None
        if declared is not None and declared > self.limit:
            await self._refuse(send, declared)
            return
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            body = message.get("body", b"")
            size += len(body)
            if size > self.limit:
                await self._refuse(send, None)
                return
            chunks.append(body)
            if not message.get("more_body", False):
                break
        whole = b"".join(chunks)
        sent = False

        async def replay() -> Message:
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": whole, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    async def _refuse(self, send: Send, size: int | None) -> None:
        what = f"{size} bytes" if size is not None else "more bytes"
        body = json.dumps(error_body([("body", f"the request body has {what} than the limit of {self.limit} bytes")
                                      if size is None else
                                      ("body", f"the request body has {what}; the limit is {self.limit} bytes")])).encode()
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
                                (b"connection", b"close")]})
        await send({"type": "http.response.body", "body": body})
