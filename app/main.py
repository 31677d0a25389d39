"""Build the FastAPI app (:func:`create_app`) and run it (:func:`serve`, behind ``tilt serve``).

The lifespan opens the store, starts the executor (which first recovers the
jobs a previous run left behind) and, when its module is present and not
switched off with ``TILT_VIEWER=0``, the viewer; on shutdown it stops them in
the reverse order. ``uvicorn --factory app.main:create_app`` works too.
"""

from __future__ import annotations

import gc
import importlib
import json
import logging
import sys
import threading
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any, AsyncIterator

from fastapi import APIRouter, FastAPI, Request
from fastapi.responses import HTMLResponse, JSONResponse, Response
from tiltcore.runs import Launcher

from . import __version__, schemas
from .api import api
from .api.deps import Context, ViewerLinks
from .auth import AuthGate, RedactTokens, Tokens, load_tokens
from .errors import BodyLimit, install
from .jobs import create_executor
from .settings import Settings, SettingsError
from .store import Store

log = logging.getLogger("tilt")
#: The page a browser gets at ``/`` (static/ beside the packages).
LANDING = Path(__file__).resolve().parent.parent / "static" / "index.html"

DESCRIPTION = """\
Compute, check and show motion plans for the tilt model of self-assembly.

Create a board (`POST /api/boards` with an instance in the native or the 2023
reference format, or with generator parameters), submit a solve job (`POST
/api/jobs`, answered 202 with a `Location`), poll it or follow its events,
then fetch its solution and its frames. Every error names the field and the
problem.
"""


def _viewer_module(settings: Settings) -> Any:
    """The viewer package, unless it is switched off (a broken one fails the start, loudly)."""
    if not settings.viewer:
        return None
    from . import viewer

    return viewer


def _start_viewer(module: Any, settings: Settings, token: str | None = None) -> Any:
    if module is None:
        return None
    try:
        # The scene server listens on loopback only: browsers reach it through /viewer/ws on the API's port.
        v = module.Viewer(settings.api_url, "127.0.0.1", settings.viewer_port, token=token)
        v.start()
        return v
    except Exception:  # the API runs without a viewer rather than not at all
        log.exception("the viewer did not start; serving the API without it")
        return None


def _warm_simulator() -> None:
    """Load the simulator's kernels in the background so the first simulate request is quick.

    Then freeze what is loaded by now (modules, compiled kernels: ~10^5 objects)
    out of the garbage collector's reach: a full collection over them stalls
    every request for about 0.1 s; afterwards it only walks newer objects.
    """
    try:
        from tiltcore.model import Board, GlueRules, Instance, Tile
        from tiltcore.sim import replay

        inst = Instance(Board.open(3, 2), (Tile(0, 0, ("a",) * 4), Tile(2, 1, ("a",) * 4)), GlueRules.of([("a", "a")]), ((0, 0), (1, 0)))
        replay(inst, "NESW")
        replay(inst, "NESW", full_tilt=True)
    except Exception:  # pragma: no cover - warming is only an optimisation
        log.exception("could not warm the simulator")
    gc.collect()
    gc.freeze()


@asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    s: Settings = app.state.settings
    store = Store(s.db).open()
    executor = create_executor(s, store, launcher=app.state.launcher)
    executor.start()
    viewer = _start_viewer(app.state.viewer_module, s, app.state.viewer_token)
    router = getattr(viewer, "router", None)
    if isinstance(router, APIRouter) and not app.state.viewer_router:
        app.include_router(router)
    links = ViewerLinks(s, viewer)
    app.state.ctx = Context(s, store, executor, links)
    threading.Thread(target=_warm_simulator, name="tilt-warm", daemon=True).start()
    if app.state.announce:
        _announce(s, executor, links)
    try:
        yield
    finally:
        app.state.ctx = None
        if viewer is not None:
            try:
                viewer.stop()
            except Exception:
                log.exception("the viewer did not stop cleanly")
        executor.stop()
        store.close()


def _announce(s: Settings, executor: Any, links: ViewerLinks) -> None:
    stats = executor.stats()
    lines = [
        f"tilt {__version__}",
        f"  API     {s.api_url}/api",
        f"  docs    {s.api_url}/docs",
        f"  viewer  {links.url or 'off (TILT_VIEWER=0 or not installed)'}",
        f"  store   {s.db}",
        f"  jobs    {stats.get('kind')}, {stats.get('workers')} worker process(es), up to {s.job_max_mb:.0f} MB each",
    ]
    print("\n".join(lines), flush=True)


def _openapi(app: FastAPI) -> dict:
    """The OpenAPI document, with our error shape and the generator body filled in."""
    if app.openapi_schema:
        return app.openapi_schema
    from fastapi.openapi.utils import get_openapi

    from .schemas import Error, GenerateRequest

    spec = get_openapi(title=app.title, version=app.version, description=app.description, routes=app.routes)
    comps = spec.setdefault("components", {}).setdefault("schemas", {})
    ref = "#/components/schemas/{model}"
    for model in (GenerateRequest, Error):
        schema = model.model_json_schema(ref_template=ref)
        comps.update(schema.pop("$defs", {}))
        comps[model.__name__] = schema
    # Validation errors come back in the Error shape, not FastAPI's default one.
    text = json.dumps(spec).replace('"#/components/schemas/HTTPValidationError"', '"#/components/schemas/Error"')
    spec = json.loads(text)
    for name in ("HTTPValidationError", "ValidationError"):
        spec["components"]["schemas"].pop(name, None)
    _integer_bounds(spec)
    _state_limits(spec, app.state.settings)
    _links(spec)
    for path, ops in spec.get("paths", {}).items():
        for op in ops.values():
            # Any route: the HTTP server itself refuses requests it cannot read (a request line or
            # headers over about 80 KB), with a plain-text 400, before the service sees them.
            op.setdefault("responses", {}).setdefault("400", {
                "description": "a request the HTTP server cannot read (say, a request line over about 80 KB), "
                "or a body that is not valid JSON"})
    if app.state.tokens is not None:
        spec["components"]["securitySchemes"] = {"bearer": {"type": "http", "scheme": "bearer",
                                                            "description": "a token from the service's tokens file"}}
        for path, ops in spec.get("paths", {}).items():
            if path.startswith("/api/") and path != "/api/health":
                for op in ops.values():
                    op["security"] = [{"bearer": []}]
    app.openapi_schema = spec
    return spec


def _integer_bounds(node: Any) -> None:
    """Bounds of integer parameters as integers (the document builder writes them as floats, and 2**63-1
    as a float is 2**63, a number the store cannot hold)."""
    from .api.deps import MAX_ID

    if isinstance(node, list):
        for item in node:
            _integer_bounds(item)
        return
    if not isinstance(node, dict):
        return
    if node.get("type") == "integer":
        for key in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
            value = node.get(key)
            if isinstance(value, float):
                node[key] = MAX_ID if value >= MAX_ID else -MAX_ID - 1 if value <= -MAX_ID - 1 else int(value)
    for value in node.values():
        _integer_bounds(value)


def _links(spec: dict) -> None:
    """OpenAPI links from what a creation answers to the routes that take its id (for clients and fuzzers)."""
    paths = spec.get("paths", {})

    def ref(path: str, method: str) -> str:
        return "#/paths/" + path.replace("~", "~0").replace("/", "~1") + "/" + method

    def link(source: tuple[str, str, str], param: str, targets: list[tuple[str, str]]) -> None:
        path, method, status = source
        response = paths.get(path, {}).get(method, {}).get("responses", {}).get(status)
        if response is None:
            return
        out = response.setdefault("links", {})
        for tpath, tmethod in targets:
            if tmethod in paths.get(tpath, {}):
                name = (tmethod + tpath.replace("/api", "").replace("{", "").replace("}", "")).replace("/", "_")
                out[name] = {"operationRef": ref(tpath, tmethod), "parameters": {param: "$response.body#/id"}}

    link(("/api/boards", "post", "201"), "board_id",
         [("/api/boards/{board_id}", "get"), ("/api/boards/{board_id}/instance", "get"),
          ("/api/boards/{board_id}/simulate", "post"), ("/api/boards/{board_id}", "delete")])
    link(("/api/jobs", "post", "202"), "job_id",
         [("/api/jobs/{job_id}", "get"), ("/api/jobs/{job_id}/solution", "get"), ("/api/jobs/{job_id}/frames", "get"),
          ("/api/jobs/{job_id}/progress", "get"), ("/api/jobs/{job_id}/events", "get"),
          ("/api/jobs/{job_id}/cancel", "post")])


def _state_limits(spec: dict, s: Settings) -> None:
    """Write the limits this service enforces into the schemas of its request bodies."""
    comps = spec["components"]["schemas"]

    def prop(model: str, name: str) -> dict:
        node = comps.get(model, {}).get("properties", {}).get(name, {})
        for branch in node.get("anyOf", ()):  # ``X | None``: the non-null branch
            if branch.get("type") not in (None, "null"):
                return branch
        return node

    def cells(node: dict) -> None:
        node["maxItems"] = s.max_tiles
        cell = node.get("items", {})
        for item in (*cell.get("prefixItems", ()), cell.get("items", {})):
            if item:
                item["maximum"] = s.max_side - 1

    prop("JobCreate", "timeout_s")["maximum"] = s.max_timeout
    cells(prop("JobCreate", "tiles"))
    cells(prop("SimulateRequest", "tiles"))
    prop("SimulateRequest", "moves")["maxLength"] = s.max_moves
    prop("PlanCreate", "moves")["maxLength"] = schemas.plan_chars(s.max_body_bytes)
    prop("GenerateParams", "size")["maximum"] = s.max_side
    prop("GenerateParams", "target_size")["maximum"] = s.max_tiles
    prop("GenerateParams", "extra")["maximum"] = max(0, s.max_tiles - 1)


def create_app(settings: Settings | None = None, announce: bool = False, launcher: Launcher | None = None) -> FastAPI:
    """The FastAPI application for ``settings`` (default: from the environment).

    ``launcher``: a run launcher for the local executor to share instead of
    starting its own (a program that makes several apps keeps one warm
    launcher for all of them); its own warm-up, niceness and planner modules
    stand for the settings' ones, and it is left running when the app stops.

    Raises :class:`SettingsError` for a planner module that does not import
    and for a tokens file that cannot be used (naming the file and the line).
    """
    settings = settings or Settings.from_env()
    tokens: Tokens | None = load_tokens(settings.api_tokens) if settings.api_tokens else None
    for name in settings.planner_modules:  # plugins register planners in the API and in the workers
        try:
            importlib.import_module(name)
        except ImportError as e:
            raise SettingsError(f"TILT_PLANNER_MODULES: cannot import {name!r} ({e})") from None
    app = FastAPI(
        title="tilt", version=__version__, description=DESCRIPTION, lifespan=_lifespan,
        docs_url="/docs", redoc_url="/redoc", openapi_url="/openapi.json",
        # A body without Content-Type is read as JSON (curl --data-binary, scripts);
        # other content types are still refused with a message saying so.
        strict_content_type=False,
    )
    app.state.settings = settings
    app.state.announce = announce
    app.state.launcher = launcher
    app.state.ctx = None
    app.state.tokens = tokens
    # The viewer reads through the API like any client: with tokens it gets a read token of its own
    # (each browser's jobs go out with that browser's own token).
    app.state.viewer_token = tokens.add_internal("viewer", "read").secret if tokens is not None else None
    install(app)
    app.add_middleware(BodyLimit, limit=settings.max_body_bytes)
    app.add_middleware(AuthGate, tokens=tokens)  # outermost: 401 before anything reads the request
    app.include_router(api)
    app.state.viewer_module = _viewer_module(settings)
    router = getattr(app.state.viewer_module, "router", None)
    app.state.viewer_router = isinstance(router, APIRouter)
    if app.state.viewer_router:
        app.include_router(router)

    app.openapi = lambda: _openapi(app)  # type: ignore[method-assign]

    @app.get("/", include_in_schema=False)
    async def index(request: Request) -> Response:
        """The landing page for browsers; a short JSON map for everyone else."""
        ctx = app.state.ctx
        viewer = ctx.links.url if ctx else None
        if "text/html" in request.headers.get("accept", "") and LANDING.is_file():
            from tiltcore.planners import DEFAULT_PLANNER

            page = LANDING.read_text()
            for key, value in (("version", __version__), ("viewer", viewer or "/viewer"),
                               ("api", settings.api_url), ("planner", DEFAULT_PLANNER)):
                page = page.replace("{" + key + "}", value)
            return HTMLResponse(page)
        return JSONResponse({"service": "tilt", "version": __version__, "api": "/api", "docs": "/docs",
                             "health": "/api/health", "viewer": viewer})

    return app


def open_door(settings: Settings) -> str | None:
    """Why the service must not start as configured (listening beyond loopback for anyone), or None."""
    if settings.loopback or settings.api_tokens is not None or settings.allow_open:
        return None
    return (f"TILT_HOST={settings.host} is reachable from other machines and no tokens are set, so anyone could"
            " delete every board; set TILT_API_TOKENS to a tokens file (NAME ROLE TOKEN per line), or"
            " TILT_ALLOW_OPEN=1 if an open service is meant")


def serve(host: str | None = None, port: int | None = None) -> int:
    """Run the service in the foreground until interrupted; print its URLs first."""
    import uvicorn

    try:
        overrides: dict[str, Any] = {}
        if host is not None:
            overrides["host"] = host
        if port is not None:
            overrides["port"] = port
        settings = Settings.from_env(**overrides)
        refusal = open_door(settings)
        if refusal:
            print(f"tilt serve: {refusal}", file=sys.stderr)
            return 2
        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
        app = create_app(settings, announce=True)
    except SettingsError as e:
        print(f"tilt serve: {e}", file=sys.stderr)
        return 2
    # Request lines may carry a viewer sign-in link (?token=...): never into the log.
    logging.getLogger("uvicorn.access").addFilter(RedactTokens())
    config = uvicorn.Config(
        app, host=settings.host, port=settings.port, log_level="info",
        access_log=settings.access_log, timeout_graceful_shutdown=5,
    )
    server = uvicorn.Server(config)
    server.run()
    return 0 if server.started else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(serve())
