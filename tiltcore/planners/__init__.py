"""Planners by name, and :func:`solve`, the one way to run them.

Every planner module registers its planners with :func:`base.register`;
:func:`solve` runs one under limits and replays every plan it calls solved,
so a wrong plan can never leave this package as a result.
"""

from __future__ import annotations

import time
import traceback
from typing import Any

from ..model import Instance
from ..sim import verify
from ..result import Status
from .base import REGISTRY, Limits, PlannerError, PlannerSpec, Progress, ProgressFn, Result, StopFn

# Each family registers its planners on import; a broken module fails here, loudly.
from . import simultaneous  # noqa: E402,F401  (bfs, gd, ggd)
from . import incremental  # noqa: E402,F401  (mmp, mmpt, dfp)
from . import rrt  # noqa: E402,F401
from . import portfolio  # noqa: E402,F401  (auto)

#: The planner used when none is named.
DEFAULT_PLANNER = "auto"

__all__ = [
    "DEFAULT_PLANNER", "Limits", "PlannerError", "PlannerSpec", "Progress", "Result", "Status",
    "check_applicable", "describe", "get", "names", "solve",
]


def names() -> list[str]:
    """Registered planner names, in registration order."""
    return list(REGISTRY)


def get(name: str) -> PlannerSpec:
    """The registered planner called ``name``.

    Parameters
    ----------
    name : str
        A name from :func:`names` (``bfs``, ``gd``, ``ggd``, ``mmp``, ``mmpt``,
        ``dfp``, ``rrt``, ``auto`` and any plugin's).

    Returns
    -------
    PlannerSpec
        Its function and what it needs of an instance.

    Raises
    ------
    PlannerError
        For an unknown name; the message lists the known ones.
    """
    try:
        return REGISTRY[name]
    except KeyError:
        raise PlannerError(f"unknown planner {name!r}; known: {', '.join(REGISTRY)}") from None


def describe() -> list[dict]:
    """Every registered planner as a dict (name, summary, needs_seed, complete, optimal)."""
    return [spec.describe() for spec in REGISTRY.values()]


def check_applicable(spec: PlannerSpec, instance: Instance) -> None:
    """Raise PlannerError if the planner cannot take the instance."""
    if spec.needs_seed and not instance.has_seed:
        raise PlannerError(f"planner {spec.name!r} needs an instance with a fixed seed tile; this one has none")


def solve(
    instance: Instance,
    planner: str = DEFAULT_PLANNER,
    timeout: float | None = 10.0,
    max_nodes: int | None = None,
    max_mb: float | None = None,
    progress: ProgressFn | None = None,
    stop: StopFn | None = None,
    options: dict[str, Any] | None = None,
) -> Result:
    """Run a planner and return its result, every solved plan verified by replay.

    Parameters
    ----------
    instance : Instance
        The board, tiles, glue rules and target.
    planner : str
        A registered name (:func:`names`); ``auto`` by default.
    timeout : float or None
        Seconds of planning before the run ends with ``timeout``; None for no limit.
    max_nodes, max_mb : int or float, optional
        Node and memory budgets; reaching one ends the run with ``budget``.
        Below the timeout, the same instance, planner, options and budget
        give the same plan on any machine (``capped`` says when the timeout
        cut the run short).
    progress : callable, optional
        Called with a :class:`Progress` about twice a second.
    stop : callable, optional
        Polled between chunks of search; True ends the run with ``cancelled``.
    options : dict, optional
        Planner-specific options.

    Returns
    -------
    Result
        ``status`` is ``solved`` only for a plan that the simulator replayed
        and found to assemble the target; a planner's crash comes back as
        ``failed`` with the reason, never as an exception.

    Raises
    ------
    PlannerError
        For an unknown planner, or one that cannot take the instance.
    """
    spec = get(planner)
    check_applicable(spec, instance)
    limits = Limits(timeout, max_nodes, max_mb, stop, progress)
    t0 = time.perf_counter()  # report
    try:
        result = spec.fn(instance, limits, dict(options or {}))
    except MemoryError:
        result = Result(Status.BUDGET, reason="out of memory")
    except PlannerError:
        raise
    except Exception as e:  # a planner bug must not take the caller down
        result = Result(Status.FAILED, reason=f"{type(e).__name__}: {e}", extra={"traceback": traceback.format_exc(limit=5)})
    result.status = Status(result.status)
    result.planner = planner
    result.seconds = time.perf_counter() - t0  # report
    result.peak_mb = max(result.peak_mb, limits.peak_mb)
    result.nodes = max(result.nodes, limits.spent)
    result.capped = limits.capped or result.status == Status.TIMEOUT
    if result.status == Status.SOLVED:
        result.length = len(result.moves)
        result.verified = verify(instance, result.moves)
        if not result.verified:
            result = Result(
                Status.FAILED, moves=result.moves, length=len(result.moves), seconds=result.seconds,
                nodes=result.nodes, peak_mb=result.peak_mb, planner=planner, capped=result.capped,
                reason="internal error: the plan did not assemble the target on replay",
            )
    else:
        result.moves, result.length, result.verified = "", 0, False
    return result
