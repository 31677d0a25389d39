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
from .base import REGISTRY, Limits, PlannerError, PlannerSpec, Progress, ProgressFn, Result, StopFn

from . import simultaneous  # noqa: E402,F401  (registers bfs, gd, ggd)

try:  # later planner families register themselves when present
    from . import incremental  # noqa: F401
except ImportError:  # pragma: no cover
    pass
try:
    from . import rrt  # noqa: F401
except ImportError:  # pragma: no cover
    pass
try:
    from . import portfolio  # noqa: F401
except ImportError:  # pragma: no cover
    pass

DEFAULT_PLANNER = "auto" if "auto" in REGISTRY else "ggd"

__all__ = [
    "DEFAULT_PLANNER", "Limits", "PlannerError", "PlannerSpec", "Progress", "Result",
    "get", "names", "solve", "describe",
]


def names() -> list[str]:
    """Registered planner names, in registration order."""
    return list(REGISTRY)


def get(name: str) -> PlannerSpec:
    """The planner called ``name``; PlannerError names the known ones otherwise."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise PlannerError(f"unknown planner {name!r}; known: {', '.join(REGISTRY)}") from None


def describe() -> list[dict]:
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

    Raises PlannerError for an unknown planner or one that cannot take the
    instance; every other failure comes back as a result with status ``failed``.
    """
    spec = get(planner)
    check_applicable(spec, instance)
    limits = Limits(timeout, max_nodes, max_mb, stop, progress)
    t0 = time.perf_counter()
    try:
        result = spec.fn(instance, limits, dict(options or {}))
    except MemoryError:
        result = Result("budget", reason="out of memory")
    except PlannerError:
        raise
    except Exception as e:  # a planner bug must not take the caller down
        result = Result("failed", reason=f"{type(e).__name__}: {e}", extra={"traceback": traceback.format_exc(limit=5)})
    result.planner = planner
    result.seconds = time.perf_counter() - t0
    result.peak_mb = max(result.peak_mb, limits.peak_mb)
    if result.status == "solved":
        result.length = len(result.moves)
        result.verified = verify(instance, result.moves)
        if not result.verified:
            result = Result(
                "failed", moves=result.moves, length=len(result.moves), seconds=result.seconds,
                nodes=result.nodes, peak_mb=result.peak_mb, planner=planner,
                reason="internal error: the plan did not assemble the target on replay",
            )
    else:
        result.moves, result.length, result.verified = "", 0, False
    return result
