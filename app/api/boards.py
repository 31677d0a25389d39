"""Boards: create (from either file format or from generator parameters), list, fetch, delete, simulate."""

from __future__ import annotations

import json
from typing import Any, Literal

from fastapi import APIRouter, Query, Request, Response
from fastapi.responses import JSONResponse
from starlette.concurrency import run_in_threadpool
from pydantic import ValidationError

from tiltcore import formats, generate
from tiltcore.formats import FormatError
from tiltcore.model import Instance, InstanceError
from tiltcore.moves import Move, TooLong, expand, replay as replay_moves, to_string
from tiltcore.sim import MoveError

from .. import schemas
from ..errors import ApiError, field_name, not_found
from ..auth import need
from .deps import BoardId, Creator, Ctx, Context, Limit, Offset, answers, next_page
from .slots import Slots

router = APIRouter(prefix="/boards", tags=["boards"])

#: Most tile positions one frames answer may hold (frames x tiles).
FRAME_BUDGET = 2_000_000
#: Bodies up to this size are parsed on the event loop, larger ones in a worker thread.
INLINE_BODY = 16_384
#: Boards up to this many cells are converted on the event loop, larger ones in a worker thread.
INLINE_CELLS = 4096
#: Boards that may be generated at once; one more gets 429 at once (each draws up to
#: Settings.generate_cells cells of boards, about 2 s here, in a thread of its own).
MAX_GENERATIONS = 2
GENERATIONS = Slots(MAX_GENERATIONS, 0.0, "generate", f"{MAX_GENERATIONS} boards are being generated")

Format = Literal["native", "reference"]

_EXAMPLES = {
    "native": {
        "summary": "an instance in the native format",
        "value": {
            "format": "tilt", "version": 1, "name": "two tiles",
            "board": {"width": 4, "height": 3, "rows": ["....", "....", "...."]},
            "glue_rules": {"pairs": [["a", "b"]], "reflexive": False},
            "tiles": [{"x": 0, "y": 0, "glues": [None, "a", None, None]},
                      {"x": 2, "y": 0, "glues": [None, None, None, "b"]}],
            "target": [[0, 0], [1, 0]],
        },
    },
    "generate": {
        "summary": "generator parameters and a seed",
        "value": {"generate": {"board": "cave", "size": 20, "target_size": 4, "extra": 1, "glues": 2, "fixed": False, "seed": 7}},
    },
    "reference": {"summary": "the 2023 reference format", "value": {"board": {"...": "..."}, "target_shape": {"tiles": []}}},
}
_CREATE_BODY = {
    "requestBody": {
        "required": True,
        "description": "An instance document in the native or the 2023 reference format (told apart by content), "
        "or `{\"generate\": {...parameters}, \"name\": optional}`.",
        "content": {"application/json": {
            "schema": {"oneOf": [{"type": "object", "required": ["board"], "not": {"required": ["generate"]},
                                  "description": "instance document (native or 2023 reference format)"},
                                 {"$ref": "#/components/schemas/GenerateRequest"}]},
            "examples": _EXAMPLES,
        }},
    }
}


# -- conversions ------------------------------------------------------------------------


def board_out(row: dict, ctx: Context) -> dict:
    bid = row["id"]
    return {
        **{k: row[k] for k in ("id", "name", "width", "height", "tiles", "target_size", "has_seed", "source", "generator", "created")},
        "origin": row.get("origin"),
        **{k: row.get(k) for k in ("best_length", "best_plan_id", "lower_bound")},
        "closed": bool(row.get("closed")),
        "viewer_url": ctx.links.board_url(bid),
        "links": {
            "self": f"/api/boards/{bid}",
            "instance": f"/api/boards/{bid}/instance",
            "simulate": f"/api/boards/{bid}/simulate",
            "jobs": f"/api/jobs?board_id={bid}",
            "plans": f"/api/boards/{bid}/plans",
        },
    }


def load_board(ctx: Context, board_id: int, field: str = "board_id") -> tuple[dict, Instance]:
    row = ctx.store.get_board(board_id)
    inst = ctx.store.board_instance(board_id) if row else None
    if row is None or inst is None:
        raise not_found(field, "board", board_id)
    return row, inst


def apply_start(inst: Instance, tiles: list | None, field: str = "tiles") -> Instance:
    """The instance with tiles moved to ``tiles`` (board order), checked like any instance."""
    if tiles is None:
        return inst
    if len(tiles) != len(inst.tiles):
        raise ApiError(422, field, f"{len(tiles)} positions for the board's {len(inst.tiles)} tiles")
    for i, (t, (x, y)) in enumerate(zip(inst.tiles, tiles)):
        if t.fixed and (x, y) != t.cell:
            raise ApiError(422, f"{field}[{i}]", f"the seed is fixed at ({t.x}, {t.y}) and cannot move to ({x}, {y})")
    try:
        return inst.with_positions([tuple(c) for c in tiles])
    except InstanceError as e:
        raise ApiError(422, e.field.replace("tiles", field, 1), e.problem) from None


def check_moves(moves: str, ctx: Context, tiles: int) -> list[Move]:
    if len(moves) > ctx.settings.max_moves:
        raise ApiError(422, "moves", f"{len(moves)} characters; at most {ctx.settings.max_moves}")
    return expand_script(moves, min(ctx.settings.max_moves, FRAME_BUDGET // max(1, tiles) - 1))


def expand_script(moves: str, most: int) -> list[Move]:
    """A move script's moves (repeats like ``(NE)x5`` and full tilts like ``N*``), at most ``most``; 422 naming where it fails."""
    try:
        return expand(moves, limit=most)
    except TooLong:
        raise ApiError(422, "moves", f"the moves expand to more than {most}; at most {most} on this board") from None
    except MoveError as e:
        raise ApiError(422, f"moves[{e.index}]", getattr(e, "problem", None) or str(e).split(": ", 1)[1]) from None


def frames(inst: Instance, moves: str | list[Move], full_tilt: bool = False, first: int = 0) -> list[dict]:
    """Frames after loading and after each move (a plain string or expanded moves), from frame ``first`` on."""
    steps = expand(moves) if isinstance(moves, str) else moves
    out = []
    for k, f in enumerate(replay_moves(inst, steps, full_tilt, first), first):
        out.append({
            "move": to_string([(steps[k - 1][0], steps[k - 1][1] and not full_tilt)]) if k else None,
            "tiles": [list(c) for c in f.xy],
            "polyominoes": [list(p) for p in f.polyominoes],
            "moved": bool(f.moved),
            "assembled": bool(f.assembled),
        })
    return out


def _check_limits(ctx: Context, width: Any, height: Any, tiles: int | None, tiles_field: str = "tiles") -> None:
    s = ctx.settings
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, int) and not isinstance(value, bool) and value > s.max_side:
            raise ApiError(422, f"board.{name}", f"{value} exceeds the limit of {s.max_side} cells per side")
    if tiles is not None and tiles > s.max_tiles:
        raise ApiError(422, tiles_field, f"{tiles} tiles exceed the limit of {s.max_tiles}")


def _precheck(ctx: Context, data: dict) -> None:
    """Refuse boards over the limits before parsing them."""
    doc = data.get("instance", data) if "board" not in data else data
    board = doc.get("board") if isinstance(doc, dict) else None
    if not isinstance(board, dict):
        return
    native = isinstance(doc.get("tiles"), list)
    tiles = doc.get("tiles") if native else board.get("tiles")
    count = len(tiles) if isinstance(tiles, list) else None
    _check_limits(ctx, board.get("width"), board.get("height"), count, "tiles" if native else "board.tiles")


def _generate(ctx: Context, data: dict) -> tuple[Instance, dict]:
    try:
        req = schemas.GenerateRequest.model_validate(data)
    except ValidationError as e:
        err = e.errors()[0]
        problem = {"missing": "missing", "extra_forbidden": "unknown field"}.get(err["type"], err["msg"])
        raise ApiError(422, field_name(err["loc"]), problem) from None
    p = req.generate
    s = ctx.settings
    if p.size > s.max_side:
        raise ApiError(422, "generate.size", f"{p.size} exceeds the limit of {s.max_side} cells per side")
    if p.target_size + p.extra > s.max_tiles:
        raise ApiError(422, "generate.extra", f"{p.target_size + p.extra} tiles exceed the limit of {s.max_tiles}")
    params = p.model_dump()
    named = {"name": req.name} if req.name else {}
    try:
        with GENERATIONS.held():
            inst = generate.generate(**params, **named, max_cells=s.generate_cells)
    except ValueError as e:
        field = getattr(e, "field", None)
        problem = getattr(e, "problem", None) or str(e)
        raise ApiError(422, f"generate.{field}" if field else "generate", problem) from None
    return inst, params


# -- routes -----------------------------------------------------------------------------


@router.post(
    "", status_code=201, response_model=schemas.BoardSummary, openapi_extra=_CREATE_BODY,
    responses={201: {"headers": {"Location": {"description": "the new board", "schema": {"type": "string"}}}},
               **answers(400, 413, 415, 422, 429)},
    summary="Create a board from an instance document or from generator parameters (role write)",
)
async def create_board(
    request: Request, response: Response, ctx: Ctx, caller: Creator,
    source: Literal["upload", "editor"] = Query("upload", description="`editor`: the board was made in the viewer's "
                                                "editor (an instance document, not generator parameters)"),
    origin: int | None = Query(None, ge=1, le=2**63 - 1, description="with `source=editor`: the board it was edited from"),
) -> dict:
    if origin is not None and source != "editor":
        raise ApiError(422, "origin", "an origin is recorded for boards made in the editor only: add source=editor")
    if origin is not None and ctx.store.get_board(origin) is None:
        raise ApiError(422, "origin", f"no board with id {origin} to have been edited from")
    raw = await request.body()
    ctype = request.headers.get("content-type", "application/json").split(";")[0].strip().lower()
    if ctype and ctype != "application/json" and not ctype.endswith("+json"):
        raise ApiError(415, "body", f"content type {ctype!r}: send JSON with Content-Type: application/json")
    # A small document is parsed in well under a millisecond: a hop to a worker
    # thread would cost more than it saves. Large ones, and generating, run off the loop.
    made = (source, origin) if source == "editor" else None
    if len(raw) > INLINE_BODY:
        row = await run_in_threadpool(lambda: _create(ctx, _decode(raw), made))
    else:
        data = _decode(raw)
        row = await run_in_threadpool(_create, ctx, data, made) if "generate" in data else _create(ctx, data, made)
    response.headers["Location"] = f"/api/boards/{row['id']}"
    return board_out(row, ctx)


def _decode(raw: bytes) -> dict:
    """The request body as a JSON object."""
    if not raw.strip():
        raise ApiError(422, "body", "a JSON body is required")
    try:
        data = json.loads(raw)
    except json.JSONDecodeError as e:
        raise ApiError(400, "body", f"not valid JSON: {e.msg} at line {e.lineno} column {e.colno}") from None
    except UnicodeDecodeError:
        raise ApiError(400, "body", "not UTF-8 text") from None
    if not isinstance(data, dict):
        raise ApiError(422, "body", "expected a JSON object: an instance document or {\"generate\": {...}}")
    return data


def _create(ctx: Context, data: dict, made: tuple[str, int | None] | None = None) -> dict:
    """Check and store a new board, from a document or from generator parameters.

    ``made``: ``("editor", origin)`` for a board made in the viewer's editor.
    """
    if "generate" in data and made is not None:
        raise ApiError(422, "source", "a board made in the editor is sent as an instance document, not generated")
    if "generate" in data:
        inst, params = _generate(ctx, data)
        source, generator = "generated", params
    else:
        _precheck(ctx, data)
        try:
            inst = formats.from_data(data)
        except FormatError as e:
            raise ApiError(422, "body" if e.field == "(document)" else e.field, e.problem) from None
        source, generator = "upload", None
    _check_limits(ctx, inst.board.width, inst.board.height, len(inst.tiles))
    if made is not None:
        return ctx.store.add_board(inst, made[0], None, made[1])
    return ctx.store.add_board(inst, source, generator)


@router.get("", response_model=schemas.BoardPage, responses=answers(422), dependencies=[need("read")],
            summary="List boards, oldest first (role read)")
async def list_boards(ctx: Ctx, offset: Offset = 0, limit: Limit = 50) -> dict:
    rows, total = ctx.store.list_boards(offset, limit)
    return {"items": [board_out(r, ctx) for r in rows], "total": total, "offset": offset, "limit": limit,
            "next": next_page("/api/boards", offset, limit, total)}


def _document(inst: Instance, format: str) -> dict:
    return formats.to_native(inst) if format == "native" else formats.to_reference(inst)


async def _document_of(inst: Instance, format: str) -> dict:
    """The instance as a document; big boards are converted off the event loop."""
    if inst.board.width * inst.board.height <= INLINE_CELLS:
        return _document(inst, format)
    return await run_in_threadpool(_document, inst, format)


@router.get("/{board_id}", response_model=schemas.BoardDetail, responses=answers(404, 422),
            dependencies=[need("read")], summary="Fetch a board with its instance in either format (role read)")
async def get_board(board_id: BoardId, ctx: Ctx, format: Format = Query("native", description="native or reference")) -> dict:
    row, inst = await _load(ctx, board_id)
    return {**board_out(row, ctx), "format": format, "instance": await _document_of(inst, format)}


@router.get("/{board_id}/instance",
            responses={200: {"content": {"application/json": {"schema": {"type": "object"}}}}, **answers(404, 422)},
            dependencies=[need("read")], summary="The board's instance document alone (a file `tilt` reads; role read)")
async def get_instance(board_id: BoardId, ctx: Ctx, format: Format = Query("native")) -> JSONResponse:
    _row, inst = await _load(ctx, board_id)
    return JSONResponse(await _document_of(inst, format))


async def _load(ctx: Context, board_id: int) -> tuple[dict, Instance]:
    """``load_board`` without parsing a board on the event loop (cached boards need no parsing)."""
    if ctx.store.cached_instance(board_id) is not None:
        return load_board(ctx, board_id, "board_id")
    return await run_in_threadpool(load_board, ctx, board_id, "board_id")


@router.delete("/{board_id}", status_code=204, responses=answers(404, 422), dependencies=[need("admin")],
               summary="Delete a board, its jobs and its plans (running jobs are cancelled; role admin)")
def delete_board(board_id: BoardId, ctx: Ctx) -> Response:
    if ctx.store.get_board(board_id) is None:
        raise not_found("board_id", "board", board_id)
    for job_id in ctx.store.board_jobs(board_id, ("queued", "running")):
        if ctx.store.request_cancel(job_id) == "requested":
            ctx.executor.cancel(job_id)
    ctx.store.delete_board(board_id)
    return Response(status_code=204)


@router.post("/{board_id}/simulate", response_model=schemas.SimulateResponse,
             responses=answers(400, 404, 413, 415, 422), dependencies=[need("read")],
             summary="Play a move string on the board (steps or full tilts) and get every frame (role read: it changes nothing)")
def simulate(board_id: BoardId, body: schemas.SimulateRequest, ctx: Ctx) -> JSONResponse:
    _row, inst = load_board(ctx, board_id, "board_id")
    inst = apply_start(inst, body.tiles)
    steps = check_moves(body.moves, ctx, len(inst.tiles))
    tilt = body.mode == "tilt"
    out = frames(inst, steps, tilt)
    moves = "".join(d for d, _ in steps) if tilt else to_string(steps)
    return JSONResponse({"board_id": board_id, "mode": body.mode, "moves": moves, "frames": out,
                         "assembled": out[-1]["assembled"]})
