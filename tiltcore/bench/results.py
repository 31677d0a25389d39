"""The results file of a sweep: append-only JSONL, one row per run, safe to kill at any point.

:class:`ResultsFile` holds the file under an exclusive lock while a sweep
writes it; every row is one whole line written with one ``write`` and
synced before the next, and a half-written last line (a kill in mid-write)
is cut off when the file is opened again.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
from pathlib import Path

from .instances import BenchError

#: Fields of a row that say which run it is: the instance (name and content digest), planner,
#: timeout and node budget (none in rows of sweeps without one).
KEY_FIELDS = ("name", "digest", "planner", "timeout", "max_nodes")
#: Result fields copied from a planner's result into a row.
RESULT_FIELDS = ("status", "moves", "length", "seconds", "nodes", "peak_mb", "verified", "reason", "lower_bound",
                 "capped")


def row_key(row: dict) -> tuple:
    """The identity of a run (KEY_FIELDS); timeouts compare as floats."""
    nodes = row.get("max_nodes")
    return (row.get("name"), row.get("digest"), row.get("planner"), float(row.get("timeout") or 0),
            None if nodes is None else int(nodes))


class ResultsFile:
    """An append-only JSONL file of rows, held under an exclusive lock while a sweep runs.

    :meth:`open` reads the rows already there and cuts off a half-written
    last line; :meth:`append` writes one whole line with a single ``write``
    and syncs it to disk before returning, so a row is either there or not.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.fd: int | None = None
        self.notes: list[str] = []

    def open(self) -> list[dict]:
        """Lock the file (creating it) and return the complete rows it holds."""
        if self.path.parent and not self.path.parent.exists():
            self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_APPEND, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            os.close(fd)
            if e.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise BenchError(f"{self.path}: another tilt bench is writing this file") from None
            raise
        self.fd = fd
        data = b""
        while chunk := os.pread(fd, 1 << 20, len(data)):
            data += chunk
        rows, keep = parse_rows(data, self.notes)
        if keep < len(data):
            os.ftruncate(fd, keep)
            os.fsync(fd)
        elif data and not data.endswith(b"\n"):  # a whole row that lost only its newline
            os.write(fd, b"\n")
            os.fsync(fd)
        return rows

    def append(self, row: dict) -> None:
        """Write one row as one line and sync it."""
        assert self.fd is not None, "open() first"
        line = (json.dumps(row, separators=(",", ":")) + "\n").encode()
        os.write(self.fd, line)
        os.fsync(self.fd)

    def close(self) -> None:
        if self.fd is not None:
            os.close(self.fd)  # releases the lock
            self.fd = None


def parse_rows(data: bytes, notes: list[str] | None = None) -> tuple[list[dict], int]:
    """Rows in JSONL ``data`` and the length of the part worth keeping.

    An unterminated last line that is not a whole JSON object is the trace
    of a write cut short; the length returned ends before it. Malformed
    lines elsewhere are skipped (and named in ``notes``).
    """
    rows: list[dict] = []
    keep = len(data)
    lines = data.split(b"\n")
    tail = lines.pop()  # b"" when the data ends with a newline
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        row = _object(line)
        if row is not None:
            rows.append(row)
        elif notes is not None:
            notes.append(f"line {n}: not a JSON object; ignored")
    if tail.strip():
        row = _object(tail)
        if row is not None:
            rows.append(row)
        else:
            keep = len(data) - len(tail)
            if notes is not None:
                notes.append(f"dropped a half-written last line ({len(tail)} bytes)")
    return rows, keep


def _object(line: bytes) -> dict | None:
    """The JSON object on one line, or None."""
    try:
        row = json.loads(line)
    except (json.JSONDecodeError, UnicodeDecodeError):
        return None
    return row if isinstance(row, dict) else None


def read_rows(path: str | Path) -> list[dict]:
    """The complete rows of a results file (without locking or repairing it)."""
    return parse_rows(Path(path).read_bytes())[0]
