"""Helpers about processes shared by the run-layer and service tests."""

from __future__ import annotations

import signal
import time

from tiltcore.runs.child import die_with_parent


def owned() -> None:
    """``preexec_fn`` of a test's child process: it gets SIGTERM once the test run ends, however it ends
    (a killed pytest included), and its own children go with it, so an interrupted run leaves nothing."""
    die_with_parent(signal.SIGTERM)


def process_gone(pid: int, timeout: float = 10.0) -> bool:
    """True once ``pid`` has exited (a zombie counts as gone)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            with open(f"/proc/{pid}/stat") as f:
                if f.read().rsplit(")", 1)[1].split()[0] in ("Z", "X"):
                    return True
        except (FileNotFoundError, ProcessLookupError):
            return True
        time.sleep(0.05)
    return False
