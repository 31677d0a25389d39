"""Pictures and animations: a board as PNG or SVG, a solved job's plan as GIF or MP4.

Both are drawn by :mod:`tiltcore.render`, the renderer ``tilt render`` uses.
The routes are plain ``def``: FastAPI runs them in its thread pool, off the
event loop. At most :data:`MAX_RENDERS` draw at once (429 beyond, after a
short wait), and one animation may hold at most :data:`MAX_PIXEL_FRAMES`
pixels summed over its frames (422 beyond, saying what to lower).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, Path, Query
from fastapi.responses import Response

from tiltcore import render
from tiltcore.moves import MoveScriptError, TooLong, expand
from tiltcore.sim import MoveError

from .. import schemas
from ..auth import need
from ..errors import ApiError, not_found
from .boards import apply_start, load_board
from .deps import Ctx
from .slots import Slots

_READ: list[Any] = [need("read")]

router = APIRouter(tags=["exports"])

#: Renders that may run at once; more wait up to RENDER_WAIT seconds, then get 429.
MAX_RENDERS = 2
RENDER_WAIT = 10.0
#: Most pixels one animation may hold, summed over its frames (2,001 frames of 600x631 fit).
MAX_PIXEL_FRAMES = 1_200_000_000
RENDERS = Slots(MAX_RENDERS, RENDER_WAIT, "render", f"{MAX_RENDERS} pictures or animations are being drawn")

_ID = Annotated[int, Path(ge=1, le=2**63 - 1)]
_MEDIA = {"png": "image/png", "svg": "image/svg+xml", "gif": "image/gif", "mp4": "video/mp4"}


def _error(code: int, why: str) -> dict:
    return {"model": schemas.Error, "description": why}


_AUTH = {401: _error(401, "no token, or one the service does not know (only when the service has tokens)"),
         403: _error(403, "the token's role is too low (read is enough)")}


def _render_error(e: render.RenderError) -> ApiError:
    return ApiError(422, e.field, e.problem)


def _script(moves: str, most: int) -> list:
    try:
        return expand(moves, limit=most)
    except TooLong:
        raise ApiError(422, "moves", f"the script expands to more than {most} moves; at most {most}") from None
    except MoveScriptError as e:
        raise ApiError(422, f"moves[{e.index}]", e.problem) from None
    except MoveError as e:  # pragma: no cover - expand raises script errors only
        raise ApiError(422, "moves", str(e)) from None


@router.get(
    "/boards/{board_id}/image", response_class=Response, dependencies=_READ,
    responses={
        200: {"content": {"image/png": {}, "image/svg+xml": {}},
              "description": "the board drawn as the viewer shows it: PNG, or SVG with one shape per wall run, target "
              "cell and tile (a group per tile)"},
        404: _error(404, "no board with this id"),
        422: _error(422, "a parameter is out of range, or the moves cannot be read"),
        429: _error(429, "too many pictures being drawn at once; see Retry-After"),
        **_AUTH,
    },
    summary="The board as a PNG or SVG picture, at its start or after some moves",
)
def board_image(
    board_id: _ID, ctx: Ctx,
    format: Literal["png", "svg"] = Query("png", description="png or svg"),
    width: Annotated[int, Query(ge=16, le=4096, description="picture width in pixels, about: cells are whole pixels, 2 to 64 each")] = render.IMAGE_WIDTH,
    moves: Annotated[str | None, Query(max_length=20_000, description="a move script played from the start first (as in simulate)")] = None,
    mode: Literal["step", "tilt"] = Query("step", description="`tilt`: every move of `moves` is a full tilt"),
) -> Response:
    _row, inst = load_board(ctx, board_id, "board_id")
    xy = None
    if moves:
        steps = _script(moves, ctx.settings.max_moves)
        xy = render.plan_of(inst, steps, mode == "tilt").frames[-1].xy
    with RENDERS.held():
        try:
            data = render.board_image(inst, format, xy, width)
        except render.RenderError as e:
            raise _render_error(e) from None
    return Response(data, media_type=_MEDIA[format],
                    headers={"Content-Disposition": f'inline; filename="board-{board_id}.{format}"'})


@router.get(
    "/jobs/{job_id}/animation", response_class=Response, dependencies=_READ,
    responses={
        200: {"content": {"image/gif": {}, "video/mp4": {}},
              "description": "the plan, one frame per step (plus the start) with the step counter drawn in; `smooth` "
              "adds in-between frames"},
        404: _error(404, "no job with this id (or its board is gone)"),
        409: _error(409, "the job is not solved, so it has no plan"),
        422: _error(422, "a parameter is out of range, `start`/`end` lie outside the plan, or the animation would be "
                    "too large (frames x pixels)"),
        429: _error(429, "too many pictures being drawn at once; see Retry-After"),
        **_AUTH,
    },
    summary="A solved job's plan as a GIF or an MP4",
)
def job_animation(
    job_id: _ID, ctx: Ctx,
    format: Literal["gif", "mp4"] = Query("gif", description="gif or mp4"),
    fps: Annotated[float, Query(ge=1, le=50, description="frames per second")] = 4.0,
    start: Annotated[int | None, Query(ge=0, description="first step shown (0 = the start configuration)")] = None,
    end: Annotated[int | None, Query(ge=0, description="last step shown (default: the plan's last)")] = None,
    width: Annotated[int, Query(ge=16, le=2048, description="picture width in pixels, about")] = render.ANIMATION_WIDTH,
    smooth: Annotated[int, Query(ge=0, le=30, description="in-between frames per step, so tiles slide (0 = none)")] = 0,
) -> Response:
    job = ctx.store.get_job(job_id)
    if job is None:
        raise not_found("job_id", "job", job_id)
    if job["status"] != "solved" or not job.get("result"):
        if job["status"] in ("queued", "running"):
            problem = f"job {job_id} is {job['status']}; its animation comes once it is solved"
        else:
            problem = f"job {job_id} ended {job['status']}; only a solved job has a plan to animate"
        raise ApiError(409, "status", problem)
    moves = job["result"]["moves"]
    _row, inst = load_board(ctx, job["board_id"], "board_id")
    inst = apply_start(inst, job.get("start"))
    try:
        frames, w, h = render.animation_size(inst, len(moves), width, smooth, start, end)
    except render.RenderError as e:
        raise _render_error(e) from None
    if frames * w * h > MAX_PIXEL_FRAMES:
        raise ApiError(422, "frames", f"{frames} frames of {w}x{h} pixels are {frames * w * h / 1e6:.0f} million pixels;"
                       f" at most {MAX_PIXEL_FRAMES / 1e6:.0f} million: lower width or smooth, or show fewer steps"
                       " with start and end")
    with RENDERS.held():
        try:
            data = render.animation_bytes(inst, moves, format, fps=fps, width=width, smooth=smooth, start=start, end=end)
        except render.RenderError as e:
            raise _render_error(e) from None
    return Response(data, media_type=_MEDIA[format],
                    headers={"Content-Disposition": f'inline; filename="job-{job_id}.{format}"'})
