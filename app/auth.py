"""Who may do what: access tokens, roles, and the checks every route makes.

A tokens file (``TILT_API_TOKENS``) holds one token per line, ``NAME ROLE
TOKEN`` separated by blanks; ``#`` starts a comment. Roles are ordered
``read`` < ``write`` < ``admin``: ``read`` looks (GET routes and
``simulate``, which changes nothing), ``write`` also creates boards and jobs
and cancels jobs, ``admin`` also deletes.

:class:`AuthGate` (ASGI middleware) answers 401 to a request under ``/api``
(``/api/health`` excepted) or ``/viewer`` without a known token, before any
route or body is looked at, and leaves the :class:`Caller` in the request
state; the route's dependency (:func:`need`) then answers 403 when the
caller's role is too low. Without a tokens file every caller is an anonymous
``admin`` known by its address, which is what the service was before tokens.
Tokens are compared in constant time and never written to a log.
"""

from __future__ import annotations

import hmac
import html
import json
import logging
import re
import secrets
from dataclasses import dataclass, field
from http.cookies import SimpleCookie
from pathlib import Path
from typing import Annotated, Any, Iterable
from urllib.parse import parse_qsl, urlencode

from fastapi import Depends, Request

from .errors import ApiError, error_body
from .settings import SettingsError

ROLES = ("read", "write", "admin")
RANK = {role: i for i, role in enumerate(ROLES, 1)}
#: The cookie the viewer pages set after a sign-in with ``?token=``.
COOKIE = "tilt_token"
#: Paths anyone may fetch, tokens or not (no data behind them).
OPEN_PATHS = ("/api/health",)
#: Shortest token a file may hold: a guessable token is no lock.
MIN_TOKEN = 16
_NAME = re.compile(r"^[A-Za-z0-9_.@-]{1,64}$")


class TokenFileError(SettingsError):
    """A tokens file the service cannot use; the message names the file, the line and the problem."""


@dataclass(frozen=True)
class Token:
    """One access token: who holds it (``name``), what it may do (``role``), the secret itself."""

    name: str
    role: str
    secret: str = field(repr=False)


@dataclass(frozen=True)
class Caller:
    """Who sent a request: a token's name and role, or (without tokens) nobody in particular."""

    name: str | None
    role: str
    address: str

    @property
    def key(self) -> str:
        """What fair-use limits count by: the token's name, else the client's address."""
        return f"token:{self.name}" if self.name else f"addr:{self.address}"


def parse_tokens(text: str, source: str = "tokens") -> tuple[Token, ...]:
    """Tokens from the text of a tokens file.

    Parameters
    ----------
    text : str
        Lines of ``NAME ROLE TOKEN``; blanks between, ``#`` starts a comment.
    source : str
        What to call the text in errors (the file's path).

    Returns
    -------
    tuple of Token
        In file order. Names and tokens are unique, tokens printable ASCII of
        at least 16 characters; otherwise :class:`TokenFileError` names
        ``source``, the line and the problem.
    """
    out: list[Token] = []
    names: dict[str, int] = {}
    secrets_seen: dict[str, int] = {}
    for n, line in enumerate(text.splitlines(), 1):
        words = line.split("#", 1)[0].split()
        if not words:
            continue
        where = f"{source}, line {n}"
        if len(words) != 3:
            raise TokenFileError(f"{where}: expected NAME ROLE TOKEN, got {len(words)} field(s)")
        name, role, secret = words
        if not _NAME.match(name):
            raise TokenFileError(f"{where}: name {name!r} must be 1-64 letters, digits or _.@-")
        if role not in RANK:
            raise TokenFileError(f"{where}: role {role!r} is not one of {', '.join(ROLES)}")
        if not (secret.isascii() and secret.isprintable()):
            raise TokenFileError(f"{where}: the token of {name!r} must be printable ASCII")
        if len(secret) < MIN_TOKEN:
            raise TokenFileError(f"{where}: the token of {name!r} has {len(secret)} characters; at least {MIN_TOKEN}")
        if name in names:
            raise TokenFileError(f"{where}: name {name!r} is already used on line {names[name]}")
        if secret in secrets_seen:
            raise TokenFileError(f"{where}: the token of {name!r} is the same as the one on line {secrets_seen[secret]}")
        names[name] = n
        secrets_seen[secret] = n
        out.append(Token(name, role, secret))
    if not out:
        raise TokenFileError(f"{source}: no tokens in the file (lines are NAME ROLE TOKEN)")
    return tuple(out)


def load_tokens(path: str | Path) -> "Tokens":
    """The tokens in the file at ``path``.

    Parameters
    ----------
    path : str or Path
        The tokens file (``TILT_API_TOKENS``).

    Returns
    -------
    Tokens
        Raises :class:`TokenFileError` if the file cannot be read or has a bad line.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise TokenFileError(f"TILT_API_TOKENS: cannot read {p} ({getattr(e, 'strerror', None) or e})") from None
    return Tokens(parse_tokens(text, str(p)))


class Tokens:
    """The tokens the service accepts."""

    def __init__(self, tokens: Iterable[Token]):
        self.tokens = tuple(tokens)

    def add_internal(self, name: str, role: str) -> Token:
        """A fresh random token for a part of the service itself (the viewer), kept in memory only."""
        token = Token(name, role, secrets.token_urlsafe(32))
        self.tokens = (*self.tokens, token)
        return token

    def match(self, secret: str | None) -> Token | None:
        """The token ``secret`` is, or None; every token is compared, in constant time each."""
        if not secret:
            return None
        given = secret.encode("utf-8", "surrogateescape")
        found = None
        for t in self.tokens:
            if hmac.compare_digest(given, t.secret.encode("utf-8")):
                found = t
        return found

    def names(self) -> list[str]:
        return [t.name for t in self.tokens]


# -- the gate --------------------------------------------------------------------------


def _guarded(path: str) -> str | None:
    """``"api"`` or ``"viewer"`` for paths that need a token, else None."""
    if path in OPEN_PATHS:
        return None
    if path == "/api" or path.startswith("/api/"):
        return "api"
    if path == "/viewer" or path.startswith("/viewer/"):
        return "viewer"
    return None


def _header(scope: dict, name: bytes) -> str | None:
    for k, v in scope.get("headers", ()):
        if k == name:
            return v.decode("latin-1")
    return None


def bearer(authorization: str | None) -> str | None:
    """The token of an ``Authorization: Bearer <token>`` header."""
    if not authorization:
        return None
    scheme, _, value = authorization.strip().partition(" ")
    return value.strip() or None if scheme.lower() == "bearer" else None


def _cookie(scope: dict) -> str | None:
    raw = _header(scope, b"cookie")
    if not raw:
        return None
    jar: SimpleCookie = SimpleCookie()
    try:
        jar.load(raw)
    except Exception:  # a malformed cookie header is no token
        return None
    morsel = jar.get(COOKIE)
    return morsel.value if morsel else None


class AuthGate:
    """ASGI middleware: who is calling, and 401 for a guarded path without a known token.

    ``tokens`` None: every caller is an anonymous admin. Viewer pages also
    take the ``tilt_token`` cookie, and ``?token=`` once, which sets the
    cookie (HttpOnly, SameSite=Strict) and redirects to the same page without it.
    """

    def __init__(self, app: Any, tokens: Tokens | None):
        self.app = app
        self.tokens = tokens

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        client = scope.get("client")
        address = str(client[0]) if client else "unknown"
        state = scope.setdefault("state", {})
        if self.tokens is None:
            state["caller"] = Caller(None, "admin", address)
            await self.app(scope, receive, send)
            return
        kind = _guarded(scope.get("path", ""))
        given = bearer(_header(scope, b"authorization"))
        if kind == "viewer":
            query = dict(parse_qsl(scope.get("query_string", b"").decode("latin-1")))
            if given is None and query.get("token") and scope["type"] == "http":
                await self._sign_in(scope, send, query)
                return
            given = given or _cookie(scope)
        token = self.tokens.match(given)
        if token is not None:
            state["caller"] = Caller(token.name, token.role, address)
        if kind is None or token is not None:
            await self.app(scope, receive, send)
            return
        if scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 1008, "reason": "a token is needed"})
            return
        if kind == "viewer":
            await _send(send, 401, _login_page(scope, bad=given is not None), "text/html; charset=utf-8")
            return
        problem = ("the token is not known" if given else
                   "this service needs a token: send Authorization: Bearer <token>")
        challenge = 'Bearer realm="tilt"' + (', error="invalid_token"' if given else "")
        body = _json(error_body([("authorization", problem)]))
        await _send(send, 401, body, "application/json", [(b"www-authenticate", challenge.encode())])

    async def _sign_in(self, scope: dict, send: Any, query: dict) -> None:
        token = self.tokens.match(query.get("token")) if self.tokens else None
        if token is None:
            await _send(send, 401, _login_page(scope, bad=True), "text/html; charset=utf-8")
            return
        rest = {k: v for k, v in query.items() if k != "token"}
        location = scope.get("path", "/viewer") + (f"?{urlencode(rest)}" if rest else "")
        secure = "; Secure" if scope.get("scheme") in ("https", "wss") else ""
        cookie = f"{COOKIE}={token.secret}; Path=/; HttpOnly; SameSite=Strict{secure}"
        await _send(send, 303, b"", "text/plain", [(b"location", location.encode()), (b"set-cookie", cookie.encode()),
                                                 (b"cache-control", b"no-store")])


def _json(body: dict) -> bytes:
    return json.dumps(body).encode()


async def _send(send: Any, status: int, body: bytes, ctype: str, headers: list[tuple[bytes, bytes]] | None = None) -> None:
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", ctype.encode()), (b"content-length", str(len(body)).encode()),
                            *(headers or [])]})
    await send({"type": "http.response.body", "body": body})


def _login_page(scope: dict, bad: bool) -> bytes:
    path = html.escape(scope.get("path", "/viewer"), quote=True)
    note = "<p style='color:#b00'>That token is not known.</p>" if bad else ""
    return (
        "<!doctype html><html><head><meta charset='utf-8'><title>tilt: sign in</title></head>"
        "<body style='font-family:sans-serif;max-width:32em;margin:4em auto'>"
        f"<h1>tilt viewer</h1><p>This service needs an access token.</p>{note}"
        f"<form method='get' action='{path}'><input name='token' type='password' size='40' autofocus "
        "placeholder='token'> <button>Sign in</button></form></body></html>"
    ).encode()


# -- dependencies ----------------------------------------------------------------------


def caller_of(request: Request) -> Caller:
    """The caller the gate recognised (a fallback for apps built without the gate)."""
    caller = getattr(request.state, "caller", None)
    if caller is None:
        if getattr(request.app.state, "tokens", None) is not None:
            raise ApiError(401, "authorization", "this service needs a token: send Authorization: Bearer <token>",
                           headers={"WWW-Authenticate": 'Bearer realm="tilt"'})
        client = request.client
        caller = Caller(None, "admin", client.host if client else "unknown")
    return caller


def need(role: str) -> Any:
    """A dependency that lets callers with at least ``role`` through and answers 403 to the others.

    Parameters
    ----------
    role : {"read", "write", "admin"}
        The least role the route needs.

    Returns
    -------
    fastapi.params.Depends
        For ``dependencies=[...]`` or ``Annotated[Caller, need(...)]``; it gives the :class:`Caller`.
    """
    assert role in RANK, role

    def check(request: Request) -> Caller:
        caller = caller_of(request)
        if RANK[caller.role] < RANK[role]:
            raise ApiError(403, "authorization", f"token {caller.name!r} has role {caller.role}; this needs {role}")
        return caller

    check.__name__ = f"need_{role}"
    return Depends(check)


Reader = Annotated[Caller, need("read")]
Writer = Annotated[Caller, need("write")]
Admin = Annotated[Caller, need("admin")]


class RedactTokens(logging.Filter):
    """A log filter that blanks ``token=...`` in request lines (the viewer's sign-in link)."""

    _pattern = re.compile(r"(token=)[^&\s\"]*", re.IGNORECASE)

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.args, tuple):
            record.args = tuple(self._pattern.sub(r"\1***", a) if isinstance(a, str) else a for a in record.args)
        elif isinstance(record.msg, str):
            record.msg = self._pattern.sub(r"\1***", record.msg)
        return True
