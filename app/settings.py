"""Service settings, read from ``TILT_*`` environment variables.

One frozen value built once at start-up; a bad value stops the service with
a message naming the variable, instead of surfacing later as a 500.
"""

from __future__ import annotations

import ipaddress
import os
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, Mapping


class SettingsError(ValueError):
    """An environment variable with a value the service cannot use."""


def cores() -> int:
    """CPU cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def total_ram_mb() -> float:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**20
    except (ValueError, OSError):  # pragma: no cover
        return 8192.0


@dataclass(frozen=True)
class Settings:
    """Everything the service reads from its environment (README, Service)."""

    db: Path = Path("data/tilt.db")
    host: str = "127.0.0.1"
    port: int = 8000
    viewer: bool = True
    viewer_port: int = 8080
    access_log: bool = False
    workers: int = 1
    dask_scheduler: str | None = None
    dask_security: Path | None = None
    planner_modules: tuple[str, ...] = ()
    # limits
    max_side: int = 256
    max_tiles: int = 400
    max_body_bytes: int = 4 * 2**20
    max_queue: int = 200
    max_timeout: float = 3600.0
    default_timeout: float = 60.0
    max_moves: int = 20000
    #: Cells of boards one generated board may draw (tiltcore.generate's work budget): about 2 s here.
    generate_cells: int = 800_000
    # job processes
    job_max_mb: float = 2048.0
    job_grace: float = 3.0
    job_nice: int = 10
    #: Load every planner's kernels when the service starts (off: each run loads those its planner uses).
    job_warm: bool = True

    @property
    def member_workers(self) -> int:
        """Processes one ``auto`` job may run its members on: the cores the job slots leave each.

        Its default and its limit; a job's processes share its memory cap.
        """
        return max(1, cores() // max(1, self.workers))
    # who may do what (app/auth.py) and fair use
    api_tokens: Path | None = None
    allow_open: bool = False
    max_active_jobs: int = 100
    create_rate: float = 50.0
    create_burst: int = 200

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None, **overrides: Any) -> "Settings":
        """Settings from ``env`` (default: the process environment), then ``overrides``."""
        env = os.environ if env is None else env
        workers_default = max(1, cores() - 1)
        values: dict[str, Any] = {
            "db": Path(_get(env, "TILT_DB", str, "data/tilt.db")),
            "host": _get(env, "TILT_HOST", str, "127.0.0.1"),
            "port": _get(env, "TILT_PORT", int, 8000, 1, 65535),
            "viewer": _get(env, "TILT_VIEWER", _flag, True),
            "viewer_port": _get(env, "TILT_VIEWER_PORT", int, 8080, 1, 65535),
            "access_log": _get(env, "TILT_ACCESS_LOG", _flag, False),
            "workers": _get(env, "TILT_WORKERS", int, workers_default, 1, 1024),
            "dask_scheduler": _get(env, "TILT_DASK_SCHEDULER", str, None) or None,
            "dask_security": Path(d) if (d := _get(env, "TILT_DASK_SECURITY", str, "").strip()) else None,
            "planner_modules": tuple(m.strip() for m in _get(env, "TILT_PLANNER_MODULES", str, "").split(",") if m.strip()),
            "max_side": _get(env, "TILT_MAX_SIDE", int, 256, 1, 1000),
            "max_tiles": _get(env, "TILT_MAX_TILES", int, 400, 1),
            "max_body_bytes": _get(env, "TILT_MAX_BODY_BYTES", int, 4 * 2**20, 1024),
            "max_queue": _get(env, "TILT_MAX_QUEUE", int, 200, 1),
            "max_timeout": _get(env, "TILT_MAX_TIMEOUT", float, 3600.0, 0.001),
            "default_timeout": _get(env, "TILT_DEFAULT_TIMEOUT", float, 60.0, 0.001),
            "max_moves": _get(env, "TILT_MAX_MOVES", int, 20000, 1),
            "generate_cells": _get(env, "TILT_GENERATE_CELLS", int, 800_000, 1),
            "job_grace": _get(env, "TILT_JOB_GRACE", float, 3.0, 0.0),
            "job_nice": _get(env, "TILT_JOB_NICE", int, 10, 0, 19),
            "job_warm": _get(env, "TILT_JOB_WARM", _flag, True),
            "api_tokens": Path(t) if (t := _get(env, "TILT_API_TOKENS", str, "").strip()) else None,
            "allow_open": _get(env, "TILT_ALLOW_OPEN", _flag, False),
            "max_active_jobs": _get(env, "TILT_MAX_ACTIVE_JOBS", int, 100, 0),
            "create_rate": _get(env, "TILT_CREATE_RATE", float, 50.0, 0.0),
            "create_burst": _get(env, "TILT_CREATE_BURST", int, 200, 1),
        }
        share = 0.75 * total_ram_mb() / values["workers"]
        values["job_max_mb"] = _get(env, "TILT_JOB_MAX_MB", float, max(256.0, min(share, 16384.0)), 16.0)
        values.update(overrides)
        s = cls(**values)
        if s.default_timeout > s.max_timeout:
            s = replace(s, default_timeout=s.max_timeout)
        return s

    @property
    def client_host(self) -> str:
        """The host name a client on this machine uses to reach the service."""
        return "127.0.0.1" if self.host in ("", "0.0.0.0", "::") else self.host

    @property
    def loopback(self) -> bool:
        """True if the service listens on this machine's loopback interface only."""
        if self.host == "localhost":
            return True
        try:
            return ipaddress.ip_address(self.host.strip("[]")).is_loopback
        except ValueError:
            return False

    @property
    def fair_use(self) -> bool:
        """Whether fair-use limits apply: with tokens (per token), or open beyond loopback (per address).

        On loopback without tokens every caller is the same trusted local user,
        so a per-address limit would only throttle that one user.
        """
        return self.api_tokens is not None or not self.loopback

    @property
    def api_url(self) -> str:
        host = f"[{self.client_host}]" if ":" in self.client_host else self.client_host
        return f"http://{host}:{self.port}"

    def public(self) -> dict:
        """The settings as plain values (for logs and the health route)."""
        return {f.name: (str(v) if isinstance(v := getattr(self, f.name), Path) else v) for f in fields(self)}


def _flag(text: str) -> bool:
    low = text.strip().lower()
    if low in ("1", "true", "yes", "on"):
        return True
    if low in ("0", "false", "no", "off", ""):
        return False
    raise ValueError("expected 1 or 0")


def _get(env: Mapping[str, str], name: str, kind: Any, default: Any, low: float | None = None, high: float | None = None) -> Any:
    raw = env.get(name)
    if raw is None or (raw.strip() == "" and kind is not str):
        return default
    try:
        value = kind(raw.strip()) if kind is not str else raw
    except ValueError:
        what = {int: "an integer", float: "a number", _flag: "1 or 0"}.get(kind, "a value")
        raise SettingsError(f"{name}: expected {what}, got {raw!r}") from None
    if low is not None and value < low:
        raise SettingsError(f"{name}: {value} is below the least allowed value {low:g}")
    if high is not None and value > high:
        raise SettingsError(f"{name}: {value} is above the largest allowed value {high:g}")
    return value
