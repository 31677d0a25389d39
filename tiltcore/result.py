"""The vocabulary every layer shares: status words, the result record, progress reports.

Planners, the run layer, sweeps, reports, the store, the API schemas and the
viewer all speak of runs and jobs in these words and records; this module is
their one definition and imports nothing heavier than the standard library.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from enum import StrEnum
from typing import Any


class Status(StrEnum):
    """Where a job stands, and how a planner run ended (DESIGN.md, Planners).

    Members are strings (``Status.SOLVED == "solved"``), so they go into
    JSON, SQLite and comparisons with plain words unchanged.
    """

    QUEUED = "queued"
    RUNNING = "running"
    SOLVED = "solved"
    INFEASIBLE = "infeasible"
    TIMEOUT = "timeout"
    BUDGET = "budget"
    CANCELLED = "cancelled"
    FAILED = "failed"


#: How a planner run can end.
RUN_ENDS: tuple[Status, ...] = tuple(s for s in Status if s not in (Status.QUEUED, Status.RUNNING))
#: How a job can end: a run out of budget is a failed job with the budget as its reason.
JOB_ENDS: tuple[Status, ...] = tuple(s for s in RUN_ENDS if s is not Status.BUDGET)
#: Every state a job can be in.
JOB_STATES: tuple[Status, ...] = (Status.QUEUED, Status.RUNNING, *JOB_ENDS)
#: Ends that are facts about the instance, whatever else stopped the run.
VERDICTS: tuple[Status, ...] = (Status.SOLVED, Status.INFEASIBLE)


@dataclass
class Progress:
    """A live report: nodes stored, frontier size, best heuristic value, seconds.

    ``length`` is the length of the best plan found so far, set by runs that
    go on improving a plan (phase ``improve``) and None otherwise.
    """

    nodes: int
    frontier: int
    best_h: float | None
    elapsed: float
    phase: str = ""
    length: int | None = None

    def to_dict(self) -> dict:
        """The report as JSON-ready values (as the run layer sends it on)."""
        d = {"nodes": int(self.nodes), "frontier": int(self.frontier), "best_h": self.best_h,
             "elapsed": round(float(self.elapsed), 3), "phase": self.phase}
        if self.length is not None:
            d["length"] = int(self.length)
        return finite(d)


@dataclass
class Result:
    """The outcome of one planner run (DESIGN.md, Planners).

    Parameters
    ----------
    status : Status
        How the run ended; ``solved`` only for a plan the simulator replayed.
    moves : str
        The plan over ``NESW``, empty unless solved.
    length, seconds, nodes, peak_mb, verified
        Plan length, wall seconds, search nodes stored (the work done, the
        same on any machine), peak memory in MB, and whether the replay
        assembled the target.
    capped : bool
        True if the time limit stopped some of the work: only then may
        another machine, or another load, give another answer.
    planner : str
        The registered name that produced it.
    reason : str or None
        Why a run that did not solve ended as it did.
    extra : dict
        Planner-specific figures (phases, step counts, portfolio members).
    lower_bound : int or None
        A number of steps no plan for the instance can go below, where one is
        known: h_GD of the start, or the depth an exact search exhausted (for
        an optimal plan, its length). Never above the optimum.
    """

    status: Status
    moves: str = ""
    length: int = 0
    seconds: float = 0.0
    nodes: int = 0
    peak_mb: float = 0.0
    verified: bool = False
    planner: str = ""
    reason: str | None = None
    extra: dict = field(default_factory=dict)
    lower_bound: int | None = None
    capped: bool = False

    @classmethod
    def from_dict(cls, d: dict) -> "Result":
        """The record :meth:`to_dict` made (from another process or a cluster), unknown keys left out."""
        known = {f: d[f] for f in cls.__dataclass_fields__ if f in d and d[f] is not None}
        return cls(**{**known, "status": Status(d.get("status") or Status.FAILED)})

    def to_dict(self) -> dict:
        """The record as JSON-ready values (rounded times, no inf or nan)."""
        d = asdict(self)
        d["status"] = str(self.status)
        d["peak_mb"] = round(d["peak_mb"], 3)
        d["seconds"] = round(d["seconds"], 4)
        return finite(d)


def finite(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None (JSON has no inf or nan)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(v) for v in value]
    return value
