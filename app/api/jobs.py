"""Solve jobs: submit (202), list, fetch with live progress, cancel, solution, frames, events."""

from __future__ import annotations

import asyncio
import json
import time
from typing import Annotated, AsyncIterator

from fastapi import APIRouter, Query, Request, Response
from fastapi.responses import JSONResponse, StreamingResponse
from starlette.concurrency import run_in_threadpool

from tiltcore import planners
from tiltcore.planners import PlannerError

from .. import schemas
from ..errors import ApiError, not_found
from ..auth import need
from ..store import FINAL, QueueFull, TooManyActive
from .boards import FRAME_BUDGET, apply_start, frames, load_board
from .deps import MAX_ID, Creator, Context, Ctx, JobId, Limit, Offset, answers, next_page

router = APIRouter(prefix="/jobs", tags=["jobs"])

_SUMMARY_KEYS = ("status", "length", "seconds", "nodes", "peak_mb", "verified", "reason", "lower_bound", "capped")
#: Seconds a cancel request waits for the job to stop before answering 202.
CANCEL_WAIT = 2.0
#: Seconds between two looks at a job while streaming its events.
EVENT_POLL = 0.25
#: Seconds between keep-alive comments on an idle event stream.
KEEPALIVE = 10.0


def _waiting(job: dict, ctx: Context) -> dict | None:
    """A queued job's progress while the workers still compile their kernels: phase ``compiling``."""
    if job["status"] != "queued":
        return None
    kernels = ctx.executor.stats().get("kernels", "ready")
    return None if kernels == "ready" else {"phase": "compiling", "nodes": 0}


def job_out(job: dict, ctx: Context, position: int | None = None) -> dict:
    jid = job["id"]
    result = job["result"]
    worker = job["worker"] or {}
    return {
        "id": jid,
        "board_id": job["board_id"],
        "planner": job["planner"],
        "timeout_s": job["timeout_s"],
        "options": job["options"] or {},
        "tiles": job["start"],
        "max_nodes": job["max_nodes"],
        "status": job["status"],
        "reason": job["reason"],
        "token_name": job.get("token_name"),
        "attempts": job["attempts"],
        "cancel_requested": job["cancel_requested"],
        "queue_position": position,
        "created": job["created"],
        "started": job["started"],
        "finished": job["finished"],
        "worker_pid": worker.get("pid") if job["status"] == "running" else None,
        "progress": job["progress"] or _waiting(job, ctx),
        "result": {k: result.get(k) for k in _SUMMARY_KEYS} if result else None,
        "viewer_url": ctx.links.job_url(jid),
        "links": {
            "self": f"/api/jobs/{jid}",
            "board": f"/api/boards/{job['board_id']}",
            "cancel": f"/api/jobs/{jid}/cancel",
            "solution": f"/api/jobs/{jid}/solution",
            "frames": f"/api/jobs/{jid}/frames",
            "events": f"/api/jobs/{jid}/events",
            "progress": f"/api/jobs/{jid}/progress",
        },
    }


def _job(ctx: Context, job_id: int) -> dict:
    job = ctx.store.get_job(job_id)
    if job is None:
        raise not_found("job_id", "job", job_id)
    return job


def _present(ctx: Context, job: dict) -> dict:
    position = ctx.store.queue_position(job["id"]) if job["status"] == "queued" else None
    return job_out(job, ctx, position)


def _solved(job: dict) -> dict:
    if job["status"] != "solved" or not job["result"]:
        if job["status"] in ("queued", "running"):
            problem = f"job {job['id']} is {job['status']}; a solution comes once it is solved"
        else:
            problem = f"job {job['id']} ended {job['status']}" + (f" ({job['reason']})" if job["reason"] else "") + "; it has no solution"
        raise ApiError(409, "status", problem)
    return job["result"]


# -- submit ------------------------------------------------------------------------------


@router.post("", status_code=202, response_model=schemas.Job,
             responses={202: {"headers": {"Location": {"description": "the new job", "schema": {"type": "string"}}}},
                        **answers(400, 404, 413, 415, 422, 429)},
             summary="Submit a solve job; poll the Location it answers with (role write)")
async def submit(body: schemas.JobCreate, response: Response, ctx: Ctx, caller: Creator) -> dict:
    s = ctx.settings
    planner = body.planner if body.planner is not None else planners.DEFAULT_PLANNER
    timeout = body.timeout_s if body.timeout_s is not None else s.default_timeout
    if timeout > s.max_timeout:
        raise ApiError(422, "timeout_s", f"{timeout:g} s exceeds the limit of {s.max_timeout:g} s")
    _row, inst = load_board(ctx, body.board_id, "board_id")
    inst = apply_start(inst, [list(c) for c in body.tiles] if body.tiles is not None else None)
    try:
        spec = planners.get(planner)
        planners.check_applicable(spec, inst)
    except PlannerError as e:
        raise ApiError(422, "planner", str(e)) from None
    options = job_options(body.options, spec, s.member_workers)
    try:
        job = ctx.store.add_job(
            body.board_id, planner, float(timeout), options,
            [list(c) for c in body.tiles] if body.tiles is not None else None, body.max_nodes, s.max_queue,
            token_name=caller.name, owner=caller.key, max_active=s.max_active_jobs if s.fair_use else 0,
        )
    except QueueFull as e:
        raise ApiError(429, "queue", f"{e}; retry later", headers={"Retry-After": "5"}) from None
    except TooManyActive as e:
        raise ApiError(429, "jobs", f"{e} ({e.limit}); retry once one has ended", headers={"Retry-After": "10"}) from None
    ctx.executor.notify()
    response.headers["Location"] = f"/api/jobs/{job['id']}"
    return _present(ctx, job)


def job_options(options: dict, spec: planners.PlannerSpec, most: int) -> dict:
    """A job's planner options, checked: ``workers`` from 1 to ``most`` (a planner that takes them
    gets ``most`` by default).

    A job's members run where the service puts them: ``dask`` (an address
    to connect to) and ``dask_security`` are not for jobs.
    """
    for key in ("dask", "dask_security"):
        if key in options:
            raise ApiError(422, f"options.{key}", f"jobs run where the service puts them; leave {key} out")
    workers = options.get("workers", most if spec.parallel else None)
    if workers is None:
        return options
    if not isinstance(workers, int) or isinstance(workers, bool) or not 1 <= workers <= most:
        raise ApiError(422, "options.workers", f"must be a whole number from 1 to {most} on this service")
    return {**options, "workers": workers}


# -- read ---------------------------------------------------------------------------------


@router.get("", response_model=schemas.JobPage, responses=answers(422), dependencies=[need("read")],
            summary="List jobs, oldest first, filtered by board and status (role read)")
async def list_jobs(
    ctx: Ctx,
    board_id: Annotated[int | None, Query(ge=1, le=MAX_ID, description="only this board's jobs")] = None,
    status: Annotated[list[schemas.JobStatus] | None, Query(description="one or more statuses")] = None,
    offset: Offset = 0,
    limit: Limit = 50,
) -> dict:
    rows, total = ctx.store.list_jobs(board_id, list(status) if status else None, offset, limit)
    nxt = next_page("/api/jobs", offset, limit, total, board_id=board_id)
    if nxt and status:
        nxt += "".join(f"&status={s}" for s in status)
    return {"items": [job_out(r, ctx) for r in rows], "total": total, "offset": offset, "limit": limit, "next": nxt}


@router.get("/{job_id}", response_model=schemas.Job, responses=answers(404, 422), dependencies=[need("read")],
            summary="A job: status, live progress, result summary (role read)")
async def get_job(job_id: JobId, ctx: Ctx) -> dict:
    return _present(ctx, _job(ctx, job_id))


@router.get("/{job_id}/solution", response_model=schemas.Solution, responses=answers(404, 409, 422),
            dependencies=[need("read")], summary="The plan of a solved job (role read)")
async def solution(job_id: JobId, ctx: Ctx) -> dict:
    job = _job(ctx, job_id)
    result = _solved(job)
    return {"job_id": job_id, "board_id": job["board_id"], "planner": job["planner"], "moves": result["moves"],
            "length": result["length"], "verified": bool(result["verified"]), "tiles": job["start"]}


@router.get("/{job_id}/frames", response_model=schemas.JobFrames, responses=answers(404, 409, 422),
            dependencies=[need("read")], summary="Per-step frames of a solved job's plan, for playback (role read)")
def job_frames(
    job_id: JobId, ctx: Ctx,
    offset: Annotated[int, Query(ge=0, le=MAX_ID, description="first frame (0 = the start)")] = 0,
    limit: Annotated[int | None, Query(ge=1, le=FRAME_BUDGET,
                                       description="frames to return (default: all that fit the budget)")] = None,
) -> JSONResponse:
    job = _job(ctx, job_id)
    result = _solved(job)
    _row, inst = load_board(ctx, job["board_id"], "board_id")
    inst = apply_start(inst, job["start"])
    moves = result["moves"]
    total = len(moves) + 1
    most = max(1, FRAME_BUDGET // max(1, len(inst.tiles)))
    count = min(limit or most, most)
    if limit is None and total - offset > most:
        raise ApiError(422, "limit", f"the plan has {total} frames; fetch at most {most} at a time with offset and limit")
    # Replay up to the last frame asked for, then cut out the page.
    end = min(total, offset + count)
    page = frames(inst, moves[: max(0, end - 1)], first=offset) if offset < total else []
    return JSONResponse({"job_id": job_id, "board_id": job["board_id"], "moves": moves, "offset": offset,
                         "total": total, "frames": page})


@router.get("/{job_id}/progress", response_model=schemas.ProgressHistory, responses=answers(404, 422),
            dependencies=[need("read")], summary="Progress snapshots of a job, oldest first (role read)")
async def progress_history(job_id: JobId, ctx: Ctx) -> dict:
    _job(ctx, job_id)
    return {"job_id": job_id, "snapshots": ctx.store.progress_history(job_id)}


# -- cancel -------------------------------------------------------------------------------


@router.post("/{job_id}/cancel", response_model=schemas.Job,
             responses={202: {"model": schemas.Job, "description": "the job is stopping"}, **answers(404, 409, 422)},
             dependencies=[need("write")],
             summary="Cancel a queued or running job (a running one stops within a second; role write)")
async def cancel(job_id: JobId, ctx: Ctx) -> JSONResponse:
    state = await run_in_threadpool(ctx.store.request_cancel, job_id)
    if state is None:
        raise not_found("job_id", "job", job_id)
    if state in FINAL and state != "cancelled":
        raise ApiError(409, "status", f"job {job_id} already ended {state}; nothing to cancel")
    if state == "requested":
        ctx.executor.cancel(job_id)
        end = time.monotonic() + CANCEL_WAIT
        while time.monotonic() < end:
            await asyncio.sleep(0.05)
            job = ctx.store.get_job(job_id)
            if job is None or job["status"] in FINAL:
                break
    job = _job(ctx, job_id)
    code = 200 if job["status"] in FINAL else 202
    return JSONResponse(_present(ctx, job), status_code=code)


# -- events -------------------------------------------------------------------------------


def _sse(event: str, data: dict) -> bytes:
    return f"event: {event}\ndata: {json.dumps(data, separators=(',', ':'))}\n\n".encode()


@router.get("/{job_id}/events", response_class=StreamingResponse,
            responses={200: {"content": {"text/event-stream": {}},
                             "description": "server-sent events: `job` (the job, first), `progress` (nodes, frontier, "
                             "best_h, elapsed, phase), `status` (a change of status), `end` (the final job), then the "
                             "stream closes"},
                       **answers(404, 422)},
            dependencies=[need("read")], summary="A stream of the job's progress (server-sent events; role read)")
async def events(job_id: JobId, request: Request, ctx: Ctx) -> StreamingResponse:
    first = _present(ctx, _job(ctx, job_id))

    async def stream() -> AsyncIterator[bytes]:
        yield _sse("job", first)
        status, progress_at = first["status"], (first["progress"] or {}).get("at")
        last_sent = time.monotonic()
        while status not in FINAL:
            await asyncio.sleep(EVENT_POLL)
            if await request.is_disconnected():
                return
            job = ctx.store.get_job(job_id)
            if job is None:
                yield _sse("end", {"id": job_id, "status": "deleted"})
                return
            p = job["progress"]
            if p and p.get("at") != progress_at:
                progress_at = p.get("at")
                yield _sse("progress", {**p, "status": job["status"]})
                last_sent = time.monotonic()
            if job["status"] != status:
                status = job["status"]
                if status in FINAL:
                    yield _sse("end", _present(ctx, job))
                    return
                yield _sse("status", {"id": job_id, "status": status})
                last_sent = time.monotonic()
            if time.monotonic() - last_sent > KEEPALIVE:
                yield b": keep-alive\n\n"
                last_sent = time.monotonic()
        if first["status"] in FINAL:
            yield _sse("end", first)

    return StreamingResponse(stream(), media_type="text/event-stream",
                             headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})
