"""The records and messages passed between a run's owner, the launcher and the run.

The owner (:mod:`.process`, :mod:`.launcher`) and the processes it starts
(:mod:`.child`) agree on these and on nothing else, so they live apart from
both sides. Messages are pickled tuples:

- owner -> launcher: ``("run", token)`` with the run's socket attached;
  ``("quit",)``.
- launcher -> owner: ``("ready", pid, warm_seconds)``, ``("started", token,
  pid)``, ``("exit", token, pid, exitcode, max_rss_mb, cpu_s)``.
- owner -> child: the job (a dict), later ``"stop"``.
- child -> owner: ``("progress", {...})`` about twice a second, then
  ``("result", Result.to_dict())``.

:class:`RunOutcome` is what the owner makes of a run in the end; the helpers
below word and fill in the outcome of a run that reported no result itself.
"""

from __future__ import annotations

import os
import signal
from dataclasses import asdict, dataclass
from typing import Any

from ..result import Result, Status


class RunnerError(RuntimeError):
    """The launcher could not be started or stopped answering."""


@dataclass
class RunOutcome:
    """How a run ended: the planner's result, or what happened to its process.

    ``status`` is the planner's (one of :data:`tiltcore.result.RUN_ENDS`);
    ``result`` is its :class:`~tiltcore.result.Result` as a dict; ``killed``
    says why the run's process was killed (``deadline`` or ``cancel``), if it
    was. ``pid``, ``worker`` (host name or Dask address) and ``load`` (that
    machine's load average then) say where it ran.
    """

    status: Status
    result: dict
    reason: str | None = None
    exitcode: int | None = None
    killed: str | None = None
    max_rss_mb: float | None = None
    cpu_s: float | None = None
    wall_s: float = 0.0
    pid: int | None = None
    worker: str | None = None
    load: float | None = None

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "RunOutcome":
        return cls(**{**d, "status": Status(d["status"])})

    @classmethod
    def ended(cls, status: Status, reason: str, **fields: Any) -> "RunOutcome":
        """An outcome for a run that never reported a result of its own."""
        return cls(Status(status), _ended(status, reason), reason, **fields)

    def process(self) -> dict:
        """What is known of the run's process, for a job's stored result."""
        return {"pid": self.pid, "worker": self.worker, "exitcode": self.exitcode, "killed": self.killed,
                "max_rss_mb": self.max_rss_mb, "cpu_s": self.cpu_s, "wall_s": self.wall_s}


@dataclass
class _Exit:
    pid: int
    exitcode: int
    max_rss_mb: float
    cpu_s: float


def _ended(status: Status, reason: str, **fields: Any) -> dict:
    """The result dict of a run that produced none of its own."""
    return Result(Status(status), reason=reason, **fields).to_dict()


def load_average() -> float | None:
    """This machine's load average over the last minute (runtimes mean little without it)."""
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:  # pragma: no cover
        return None


def describe_exit(exitcode: int | None) -> str:
    """A reason for a child that ended without reporting a result."""
    if exitcode is None:
        return "worker process vanished without reporting a result"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        if -exitcode == signal.SIGKILL:
            return f"worker process killed ({name}): out of memory or killed from outside"
        return f"worker process crashed ({name})"
    return f"worker process exited with code {exitcode} before reporting a result"
