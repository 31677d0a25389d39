"""Health: is the database answering, are the workers up, how full is the queue."""

from __future__ import annotations

import time

from fastapi import APIRouter
from fastapi.responses import JSONResponse

from .. import __version__, schemas
from ..store import SCHEMA_VERSION
from .deps import Ctx

router = APIRouter(tags=["health"])


@router.get("/health", response_model=schemas.Health,
            responses={503: {"model": schemas.Health, "description": "the database or the executor is down"}},
            summary="Service health, queue and limits")
async def health(ctx: Ctx) -> JSONResponse:
    s = ctx.settings
    db_ok = ctx.store.ping()
    executor = ctx.executor.stats()
    jobs = ctx.store.counts() if db_ok else {}
    # Workers that keep failing to come up make the service unable to run jobs.
    workers_ok = executor.get("ready", True) or not executor.get("launcher_restarts")
    ok = db_ok and executor.get("alive", True) and workers_ok
    body = {
        "status": "ok" if ok else "degraded",
        "version": __version__,
        "uptime_s": round(time.time() - ctx.started, 3),
        "database": {"ok": db_ok, "path": str(s.db), "schema_version": SCHEMA_VERSION},
        "executor": executor,
        # the run launcher loads (on a fresh install: compiles) every planner's kernels before it runs jobs
        "kernels": executor.get("kernels") or ("ready" if executor.get("ready") else "waiting for the workers"),
        "jobs": jobs,
        "limits": {
            "max_side": s.max_side, "max_tiles": s.max_tiles, "max_body_bytes": s.max_body_bytes,
            "max_queue": s.max_queue, "max_timeout_s": s.max_timeout, "default_timeout_s": s.default_timeout,
            "max_moves": s.max_moves, "job_max_mb": s.job_max_mb,
            "max_active_jobs": s.max_active_jobs, "create_rate": s.create_rate, "create_burst": s.create_burst,
        },
        "auth": "tokens" if s.api_tokens is not None else "none",
        "viewer_url": ctx.links.url,
    }
    return JSONResponse(body, status_code=200 if ok else 503)
