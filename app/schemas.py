"""Request and response bodies of the API (pydantic v2), as OpenAPI shows them."""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from tiltcore.result import JOB_STATES

#: The states a job can be in: tiltcore's status words less ``budget`` (a job out of budget is failed).
JobStatus = StrEnum("JobStatus", {s.name: s.value for s in JOB_STATES})
#: Largest id the store can hold (SQLite integers are 64-bit).
MAX_ID = 2**63 - 1
#: Largest board side any setting allows; the service's own limit is in the OpenAPI document and /api/health.
SIDE_CAP = 1000
Coord = Annotated[int, Field(strict=True, ge=0, le=SIDE_CAP - 1)]
#: ``[x, y]`` in a request (a tuple: a short or long one is refused naming the missing or extra part).
Cell = tuple[Coord, Coord]
#: ``[x, y]`` in an answer: a list of two, since not every OpenAPI tool reads a tuple's ``prefixItems``.
CellOut = Annotated[list[int], Field(min_length=2, max_length=2)]


class Strict(BaseModel):
    """A request body: unknown fields are errors (a typo must not pass silently)."""

    model_config = ConfigDict(extra="forbid")


# -- errors ---------------------------------------------------------------------------


class ErrorItem(BaseModel):
    field: str = Field(description="where the problem is: a body field (`tiles[3].x`), a query or path parameter")
    problem: str


class Error(BaseModel):
    """Every 4xx and 5xx answer: the first problem, and all of them."""

    detail: str = Field(description="`field: problem` of the first problem, for people")
    field: str
    problem: str
    errors: list[ErrorItem]


# -- boards ---------------------------------------------------------------------------


class GenerateParams(Strict):
    """Parameters of the random instance generator (paper, Sec. IV-A)."""

    board: Literal["cave", "maze"] = "cave"
    size: int = Field(20, strict=True, ge=5, le=SIDE_CAP, description="board edge length (at most the service's max_side)")
    target_size: int = Field(4, strict=True, ge=1, le=SIDE_CAP * SIDE_CAP, description="tiles in the target shape")
    extra: int = Field(0, strict=True, ge=0, le=SIDE_CAP * SIDE_CAP, description="tiles beyond the target's")
    glues: int = Field(1, strict=True, ge=1, le=26, description="number of glue labels")
    fixed: bool = Field(False, strict=True, description="a fixed seed tile inside the target")
    seed: int = Field(0, strict=True, ge=-MAX_ID - 1, le=MAX_ID, description="random seed: same parameters and seed, same instance")


class GenerateRequest(Strict):
    generate: GenerateParams
    name: str | None = Field(None, max_length=200)


class Links(BaseModel):
    model_config = ConfigDict(extra="allow")
    self: str


class BoardSummary(BaseModel):
    id: int
    name: str | None
    width: int
    height: int
    tiles: int = Field(description="number of tiles")
    target_size: int
    has_seed: bool
    source: Literal["upload", "generated", "editor"] = Field(description="`editor`: made in the viewer's board editor")
    generator: dict | None = Field(None, description="generator parameters, for generated boards")
    origin: int | None = Field(None, description="the board an edited board was made from (editor boards only)")
    created: float = Field(description="seconds since the epoch")
    best_length: int | None = Field(None, description="steps of the board's shortest kept plan (null: none yet)")
    best_plan_id: int | None = Field(None, description="that plan's id (the oldest of the shortest)")
    lower_bound: int | None = Field(None, description="no plan from the board's start is shorter: the best bound "
                                    "any job proved (null: none yet)")
    closed: bool = Field(False, description="the best plan meets the lower bound: it is known to be optimal")
    viewer_url: str
    links: dict[str, str]


class BoardDetail(BoardSummary):
    format: Literal["native", "reference"]
    instance: dict[str, Any] = Field(description="the instance document in `format`")


class BoardPage(BaseModel):
    items: list[BoardSummary]
    total: int
    offset: int
    limit: int
    next: str | None = Field(None, description="URL of the next page, if any")


class SimulateRequest(Strict):
    moves: str = Field(description="a move script: N, E, S, W steps, `N*` a full tilt, `(...)` a group, `x3` after a "
                       "move or group repeats it (`(NE)x5 S*`; spaces and commas ignored, case folded); at most the "
                       "service's max_moves characters, and frames x tiles at most 2,000,000")
    mode: Literal["step", "tilt"] = Field("step", description="`step`: one cell per move; `tilt`: until nothing moves")
    tiles: list[Cell] | None = Field(
        None, description="start positions `[x, y]` per tile, in the board's tile order (default: the board's own)"
    )


class Frame(BaseModel):
    """A configuration: tile positions in the board's tile order, bonded groups."""

    move: str | None = Field(description="the move that led here (null for the start)")
    tiles: list[CellOut]
    polyominoes: list[list[int]] = Field(description="bonded groups as lists of tile indices")
    moved: bool = Field(description="whether the move moved anything")
    assembled: bool


class SimulateResponse(BaseModel):
    board_id: int
    mode: Literal["step", "tilt"]
    moves: str
    frames: list[Frame]
    assembled: bool = Field(description="whether the last frame shows the target assembled")


# -- plans ----------------------------------------------------------------------------

#: Characters of a plan's move script the service reads.
PLAN_SCRIPT_CHARS = 1_000_000


def plan_chars(max_body_bytes: int) -> int:
    """Most characters of a plan's moves that fit in a body of ``max_body_bytes`` however they are written.

    JSON may spell a character in up to 12 bytes (an escaped surrogate pair);
    4 KiB are left for the rest of the body.
    """
    return max(1, min(PLAN_SCRIPT_CHARS, (max_body_bytes - 4096) // 12))


class PlanCreate(Strict):
    moves: str = Field(max_length=PLAN_SCRIPT_CHARS, description="a move script, as `simulate` takes it; it is "
                       "replayed from the board's start and kept as the steps that move something")
    name: str | None = Field(None, max_length=200, description="what to call the plan")
    source: Literal["upload", "viewer"] = Field("upload", description="`viewer`: tilted by hand in the viewer")


class PlanSummary(BaseModel):
    id: int
    board_id: int
    name: str | None
    length: int = Field(description="steps, each moving something")
    source: Literal["job", "upload", "viewer"] = Field(description="`job`: a solved job's plan, kept by itself")
    planner: str | None = Field(None, description="the planner that found it (source `job`)")
    job_id: int | None = Field(None, description="the job that found it (source `job`)")
    token_name: str | None = Field(None, description="the token that sent it or its job (null without tokens)")
    created: float = Field(description="seconds since the epoch")
    links: dict[str, str]


class PlanDetail(PlanSummary):
    moves: str = Field(description="the steps over NESW")


class PlanPage(BaseModel):
    items: list[PlanSummary]
    total: int
    offset: int
    limit: int
    next: str | None = None


# -- jobs -----------------------------------------------------------------------------


class JobCreate(Strict):
    board_id: int = Field(strict=True, ge=1, le=MAX_ID)
    planner: str | None = Field(None, description="a name from /api/planners (default: the service's default planner)")
    timeout_s: float | None = Field(None, strict=True, gt=0, description="seconds the planner may run (default and limit: see /api/health)")
    options: dict[str, Any] = Field(default_factory=dict, description="planner options")
    tiles: list[Cell] | None = Field(
        None,
        description="solve from this configuration: start positions `[x, y]` per tile in the board's tile order "
        "(default: the board's own); frames and solution then start there",
    )
    max_nodes: int | None = Field(None, strict=True, gt=0, le=MAX_ID, description="work in stored nodes: below the time limit the same plan on any machine; a budget failure past it")


class Progress(BaseModel):
    nodes: int | None = None
    frontier: int | None = None
    best_h: float | None = Field(None, description="best heuristic value so far")
    elapsed: float | None = Field(None, description="seconds since the planner started")
    phase: str | None = None
    length: int | None = Field(None, description="length of the best plan so far (phase `improve`)")
    at: float | None = Field(None, description="when the report arrived (seconds since the epoch)")


class ResultSummary(BaseModel):
    status: str = Field(description="the planner's own status (may be `budget` where the job says `failed`)")
    length: int
    seconds: float
    nodes: int
    peak_mb: float
    verified: bool
    reason: str | None = None
    lower_bound: int | None = Field(None, description="no plan is shorter than this many steps (null: none known)")
    capped: bool | None = Field(None, description="the time limit stopped some of the work: only then may another "
                                "machine or load give another answer")


class Job(BaseModel):
    id: int
    board_id: int
    planner: str
    timeout_s: float
    options: dict[str, Any]
    tiles: list[CellOut] | None = Field(description="the start configuration, if the job was given one")
    max_nodes: int | None
    status: JobStatus
    reason: str | None
    token_name: str | None = Field(None, description="the name of the token that submitted the job (null without tokens)")
    attempts: int = Field(description="times the job was started (a restart may run it again once)")
    cancel_requested: bool
    queue_position: int | None = Field(None, description="1 = next to start (queued jobs only)")
    created: float
    started: float | None
    finished: float | None
    worker_pid: int | None = Field(None, description="the job's process while it runs")
    progress: Progress | None
    result: ResultSummary | None
    viewer_url: str
    links: dict[str, str]


class JobPage(BaseModel):
    items: list[Job]
    total: int
    offset: int
    limit: int
    next: str | None = None


class Solution(BaseModel):
    job_id: int
    board_id: int
    planner: str
    moves: str
    length: int
    verified: bool = Field(description="replayed step by step, the moves assemble the target")
    tiles: list[CellOut] | None = Field(description="the start configuration, if the job was given one")


class JobFrames(BaseModel):
    job_id: int
    board_id: int
    moves: str
    offset: int = Field(description="index of the first frame in `frames` (0 = the start)")
    total: int = Field(description="frames of the whole plan (moves + 1)")
    frames: list[Frame]


class Snapshot(BaseModel):
    at: float
    nodes: int | None = None
    frontier: int | None = None
    best_h: float | None = None
    elapsed: float | None = None
    phase: str | None = None
    length: int | None = None


class ProgressHistory(BaseModel):
    job_id: int
    snapshots: list[Snapshot]


# -- planners and health ----------------------------------------------------------------


class Planner(BaseModel):
    name: str
    summary: str
    needs_seed: bool
    complete: bool
    optimal: bool
    parallel: bool = Field(description="takes option workers: more processes give the same plan sooner")
    default: bool


class Planners(BaseModel):
    default: str
    planners: list[Planner]


class Health(BaseModel):
    status: Literal["ok", "degraded"]
    version: str
    uptime_s: float
    database: dict[str, Any]
    executor: dict[str, Any]
    kernels: str = Field("ready", description="`ready`, or how far the workers are in loading (on a fresh install: "
                         "compiling) the planners' kernels; queued jobs wait for them with phase `compiling`")
    jobs: dict[str, int]
    limits: dict[str, Any]
    auth: Literal["tokens", "none"] = Field("none", description="`tokens`: every other /api route needs a token")
    viewer_url: str | None
