"""What every executor offers the API, and how a planner outcome becomes a job's end.

The queue is the store (jobs in status ``queued``); an executor claims jobs
from it, runs them somewhere (local processes, a Dask cluster), writes their
progress and records exactly one end state per job. The API only queues,
wakes and cancels.
"""

from __future__ import annotations

from typing import Protocol

from tiltcore.model import Instance
from tiltcore.result import VERDICTS, Status
from tiltcore.runs import RunOutcome

from ..store import Store


class Executor(Protocol):
    """The verbs the API needs from an executor."""

    kind: str

    def start(self) -> None:
        """Recover jobs a previous run left behind and begin taking jobs."""

    def stop(self) -> None:
        """Stop running jobs and put them back in the queue for the next start."""

    def notify(self) -> None:
        """A job was queued: take it if a slot is free."""

    def cancel(self, job_id: int) -> None:
        """Stop a running job (its cancel request is already in the store)."""

    def stats(self) -> dict:
        """Slots, running jobs and readiness, for the health route."""


def job_instance(store: Store, job: dict) -> Instance:
    """The instance a job solves: its board, with the job's start positions if given."""
    inst = store.board_instance(job["board_id"])
    if inst is None:
        raise LookupError(f"board {job['board_id']} no longer exists")
    if job.get("start"):
        inst = inst.with_positions([tuple(c) for c in job["start"]])
    return inst


def job_end(outcome: RunOutcome, cancel_requested: bool = False) -> tuple[Status, str | None]:
    """A job's final status and reason from a run's outcome.

    Job states are fewer than planner states: a run that hit its memory or
    node budget is ``failed`` with the budget as the reason.
    """
    status, reason = outcome.status, outcome.reason
    if status == Status.BUDGET:
        if reason and "memory" in reason:
            return Status.FAILED, f"out of memory: {reason}" if not reason.startswith("out of memory") else reason
        peak = outcome.result.get("peak_mb") or 0
        return Status.FAILED, f"budget exhausted: the search stopped at its memory or node limit (peak {peak:.0f} MB)"
    if status == Status.CANCELLED or (cancel_requested and status == Status.FAILED):
        return Status.CANCELLED, "cancelled" if reason in (None, "cancelled") else reason
    if status == Status.TIMEOUT:
        return Status.TIMEOUT, reason or "the planner reached its time limit"
    if status in VERDICTS:
        return status, reason
    return Status.FAILED, reason or "the planner failed without a reason"
