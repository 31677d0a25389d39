"""Plans of a board and the records they make: upload, list, fetch, delete; best length and bound per board.

A plan is kept only after the simulator replays it from the board's start
and sees the target assembled, as the steps that move something (so its
length counts what the planners count). Every solved job's plan is kept by
the store itself (:meth:`~app.store.Store.finish_job`); the best bound any
job proved for the start is kept beside them, and a board whose best plan
meets its bound is ``closed``.
"""

from __future__ import annotations

from fastapi import APIRouter, Path, Query, Response

from tiltcore.model import Instance
from tiltcore.moves import Played, TooManySteps, play_plan

from .. import schemas
from ..auth import need
from ..errors import ApiError, not_found
from .boards import board_out, expand_script, load_board
from .deps import MAX_ID, BoardId, Creator, Context, Ctx, Limit, Offset, answers, next_page

router = APIRouter(tags=["plans"])

#: Most steps a kept plan may take, full tilts written out (at most about 1.2 s of replay here, on 200x200 boards).
MAX_PLAN_STEPS = 300_000

PlanId = Path(ge=1, le=MAX_ID, description="a plan's id")


def plan_out(row: dict) -> dict:
    """A stored plan as the API shows it (with ``moves`` when the row has them)."""
    base = f"/api/boards/{row['board_id']}"
    out = {k: row.get(k) for k in ("id", "board_id", "name", "length", "source", "planner", "job_id", "token_name",
                                   "created")}
    out["links"] = {"self": f"{base}/plans/{row['id']}", "board": base,
                    **({"job": f"/api/jobs/{row['job_id']}"} if row.get("job_id") else {})}
    if "moves" in row:
        out["moves"] = row["moves"]
    return out


def _not_assembled(inst: Instance, played: Played) -> str:
    """Why a plan that was played to its end is no plan: where the target stood, or how near it came."""
    n = len(played.steps)
    if played.first_assembled is not None:
        k = played.first_assembled
        return (f"the target is assembled after step {k} of {n}, and the steps after it take it apart:"
                f" cut the plan after step {k}")
    target = inst.target_set
    xy = played.frame.xy
    best = max(played.frame.polyominoes, key=lambda p: sum(xy[i] in target for i in p), default=())
    on = sum(xy[i] in target for i in best)
    where = (f"the polyomino nearest to it covers {on} of its {len(target)} cells"
             + (f" and has {len(best) - on} tile{'s' * (len(best) - on != 1)} off it" if len(best) > on else ""))
    played_out = f"after its {n} step{'s' * (n != 1)}" if n else "with no step that moves anything"
    return f"{played_out} (steps that move nothing left out) the target is not assembled: {where}"


def check_plan(inst: Instance, moves: str) -> str:
    """The steps of a move script that assembles the target from the board's start; 422 naming ``moves`` if not."""
    script = expand_script(moves, MAX_PLAN_STEPS)
    try:
        played = play_plan(inst, script, MAX_PLAN_STEPS)
    except TooManySteps as e:
        raise ApiError(422, "moves", f"the moves take more than {e.limit} steps (by move {e.move}, full tilts"
                       " written out); at most that many are kept") from None
    if not played.frame.assembled:
        raise ApiError(422, "moves", _not_assembled(inst, played))
    return played.steps


@router.post(
    "/boards/{board_id}/plans", status_code=201, response_model=schemas.PlanDetail,
    responses={201: {"headers": {"Location": {"description": "the new plan", "schema": {"type": "string"}}}},
               200: {"model": schemas.PlanDetail, "description": "the same steps are kept already: that plan"},
               **answers(400, 404, 413, 415, 422, 429)},
    summary="Keep a plan of the board after replaying it from its start (role write)",
)
def upload_plan(board_id: BoardId, body: schemas.PlanCreate, response: Response, ctx: Ctx, caller: Creator) -> dict:
    most = schemas.plan_chars(ctx.settings.max_body_bytes)
    if len(body.moves) > most:
        raise ApiError(422, "moves", f"{len(body.moves)} characters; at most {most} (repeats like Nx20 shorten a script)")
    _row, inst = load_board(ctx, board_id, "board_id")
    steps = check_plan(inst, body.moves)
    row, new = ctx.store.add_plan(board_id, steps, body.source, name=body.name, token_name=caller.name)
    response.status_code = 201 if new else 200
    response.headers["Location"] = f"/api/boards/{board_id}/plans/{row['id']}"
    return plan_out({**row, "moves": steps})


@router.get("/boards/{board_id}/plans", response_model=schemas.PlanPage, responses=answers(404, 422),
            dependencies=[need("read")], summary="The board's plans, shortest first (role read)")
def list_plans(board_id: BoardId, ctx: Ctx, offset: Offset = 0, limit: Limit = 50) -> dict:
    if ctx.store.get_board(board_id) is None:
        raise not_found("board_id", "board", board_id)
    rows, total = ctx.store.list_plans(board_id, offset, limit)
    return {"items": [plan_out(r) for r in rows], "total": total, "offset": offset, "limit": limit,
            "next": next_page(f"/api/boards/{board_id}/plans", offset, limit, total)}


def _plan(ctx: Context, board_id: int, plan_id: int) -> dict:
    row = ctx.store.get_plan(board_id, plan_id)
    if row is None:
        if ctx.store.get_board(board_id) is None:
            raise not_found("board_id", "board", board_id)
        raise not_found("plan_id", f"plan of board {board_id}", plan_id)
    return row


@router.get("/boards/{board_id}/plans/{plan_id}", response_model=schemas.PlanDetail, responses=answers(404, 422),
            dependencies=[need("read")], summary="One plan of the board, with its moves (role read)")
def get_plan(board_id: BoardId, ctx: Ctx, plan_id: int = PlanId) -> dict:
    return plan_out(_plan(ctx, board_id, plan_id))


@router.delete("/boards/{board_id}/plans/{plan_id}", status_code=204, responses=answers(404, 422),
               dependencies=[need("admin")], summary="Forget one plan of the board (role admin)")
def delete_plan(board_id: BoardId, ctx: Ctx, plan_id: int = PlanId) -> Response:
    _plan(ctx, board_id, plan_id)
    ctx.store.delete_plan(board_id, plan_id)
    return Response(status_code=204)


@router.get("/records", response_model=schemas.BoardPage, responses=answers(422), dependencies=[need("read")],
            summary="Boards with their best plan and lower bound, oldest first; `closed` filters (role read)")
def records(ctx: Ctx, offset: Offset = 0, limit: Limit = 50,
            closed: bool | None = Query(None, description="true: boards whose best plan is known optimal;"
                                        " false: the others")) -> dict:
    rows, total = ctx.store.list_boards(offset, limit, closed)
    return {"items": [board_out(r, ctx) for r in rows], "total": total, "offset": offset, "limit": limit,
            "next": next_page("/api/records", offset, limit, total,
                              closed=None if closed is None else str(closed).lower())}
