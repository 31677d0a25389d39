"""The typed results of the client's calls: boards, jobs, solutions, frames and pages.

Plain dataclasses filled from the service's JSON answers by :func:`_build`,
which keeps the whole answer in ``raw``; they know nothing of HTTP.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any, Mapping, TypeVar

from tiltcore.result import JOB_ENDS

#: Job states that never change again.
FINAL = frozenset(str(s) for s in JOB_ENDS)


T = TypeVar("T")


def _build(cls: type[T], data: Mapping[str, Any]) -> T:
    """A dataclass from a reply: known fields taken, the rest kept in ``raw``."""
    names = {f.name for f in fields(cls)}  # type: ignore[arg-type]
    values = {k: v for k, v in data.items() if k in names}
    return cls(**values, raw=dict(data))  # type: ignore[call-arg]


@dataclass
class Board:
    """A board the service holds; ``instance`` is filled by :meth:`Client.board` only."""

    id: int
    name: str | None = None
    width: int = 0
    height: int = 0
    tiles: int = 0
    target_size: int = 0
    has_seed: bool = False
    source: str = ""
    generator: dict | None = None
    created: float = 0.0
    best_length: int | None = None
    best_plan_id: int | None = None
    lower_bound: int | None = None
    closed: bool = False
    viewer_url: str = ""
    links: dict = field(default_factory=dict)
    instance: dict | None = None
    raw: dict = field(default_factory=dict, repr=False)


@dataclass
class Plan:
    """A plan a board keeps: ``moves`` over NESW (filled by :meth:`Client.plan` and uploads), where it came from."""

    id: int
    board_id: int
    length: int = 0
    name: str | None = None
    source: str = ""
    planner: str | None = None
    job_id: int | None = None
    token_name: str | None = None
    created: float = 0.0
    moves: str | None = None
    links: dict = field(default_factory=dict)
    raw: dict = field(default_factory=dict, repr=False)


@dataclass
class Job:
    """A solve job: its state, live progress and (once ended) result summary."""

    id: int
    board_id: int
    planner: str = ""
    timeout_s: float = 0.0
    status: str = "queued"
    reason: str | None = None
    token_name: str | None = None
    attempts: int = 0
    queue_position: int | None = None
    created: float = 0.0
    started: float | None = None
    finished: float | None = None
    progress: dict | None = None
    result: dict | None = None
    tiles: list | None = None
    viewer_url: str = ""
    links: dict = field(default_factory=dict)
    raw: dict = field(default_factory=dict, repr=False)

    @property
    def done(self) -> bool:
        """True once the job has ended (in any final state)."""
        return self.status in FINAL


@dataclass
class Solution:
    """The plan of a solved job: ``moves`` over NESW, replayed and ``verified`` by the service."""

    job_id: int
    board_id: int
    planner: str
    moves: str
    length: int
    verified: bool
    tiles: list | None = None
    raw: dict = field(default_factory=dict, repr=False)


@dataclass
class Frame:
    """One configuration of a plan: tile positions (board order), bonded groups, whether it is assembled."""

    move: str | None
    tiles: list
    polyominoes: list
    moved: bool
    assembled: bool
    raw: dict = field(default_factory=dict, repr=False)


@dataclass
class Frames:
    """Frames of a job's plan (or of a simulation), from ``offset`` on."""

    moves: str
    frames: list[Frame]
    offset: int = 0
    total: int = 0
    job_id: int | None = None
    board_id: int | None = None
    assembled: bool | None = None
    raw: dict = field(default_factory=dict, repr=False)


@dataclass
class Page:
    """One page of a listing; ``next`` is the path of the following page (None on the last)."""

    items: list
    total: int
    offset: int
    limit: int
    next: str | None = None
