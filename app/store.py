"""The service's SQLite store: boards, jobs, progress snapshots, results.

One file in WAL mode (readers never wait for the writer), one connection per
thread, a schema versioned with ``PRAGMA user_version`` and migrated forward
on open. The job queue lives here too (jobs in status ``queued``, oldest
first), so it survives a restart exactly like everything else.
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from collections import OrderedDict
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterable, Iterator

from tiltcore import formats
from tiltcore.model import Instance
from tiltcore.result import JOB_ENDS, JOB_STATES

from .migrations import MIGRATIONS

#: Terminal job states; a job in one of them never changes again.
FINAL = JOB_ENDS
#: Times a job may start; one interrupted more often is failed ``interrupted``.
MAX_ATTEMPTS = 2

SCHEMA_VERSION = len(MIGRATIONS)


class StoreError(RuntimeError):
    """A database the service cannot use (say, written by a newer version)."""


class TooManyActive(Exception):
    """One submitter already has as many queued or running jobs as it may."""

    def __init__(self, active: int, limit: int):
        super().__init__(f"{active} of your jobs are queued or running, the most one submitter may have")
        self.active = active
        self.limit = limit


class QueueFull(Exception):
    """The queue already holds as many jobs as the service accepts."""

    def __init__(self, queued: int, limit: int):
        super().__init__(f"the queue holds {queued} jobs, its limit")
        self.queued = queued
        self.limit = limit


def _loads(text: str | None) -> Any:
    return None if text is None else json.loads(text)


def _dumps(value: Any) -> str | None:
    return None if value is None else json.dumps(value, separators=(",", ":"), allow_nan=False)


class Store:
    """Access to the database file; safe to share between threads."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._local = threading.local()
        self._conns: list[sqlite3.Connection] = []
        self._lock = threading.Lock()
        self._wlock = threading.Lock()
        self._instances: OrderedDict[int, Instance] = OrderedDict()

    # -- connections and schema ----------------------------------------------------
    def open(self) -> "Store":
        """Create the file if needed and bring its schema up to date."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        conn = self.conn()
        version = conn.execute("PRAGMA user_version").fetchone()[0]
        if version > SCHEMA_VERSION:
            raise StoreError(f"{self.path}: schema version {version} is newer than this service's ({SCHEMA_VERSION})")
        for v in range(version, SCHEMA_VERSION):
            with conn:
                conn.executescript(f"BEGIN IMMEDIATE; {MIGRATIONS[v]}; PRAGMA user_version = {v + 1}; COMMIT;")
        return self

    def conn(self) -> sqlite3.Connection:
        """This thread's connection (opened on first use)."""
        c = getattr(self._local, "conn", None)
        if c is None:
            c = sqlite3.connect(self.path, timeout=30, isolation_level=None, check_same_thread=False)
            c.row_factory = sqlite3.Row
            c.execute("PRAGMA journal_mode=WAL")
            c.execute("PRAGMA synchronous=NORMAL")  # WAL + NORMAL: durable across process crashes
            c.execute("PRAGMA foreign_keys=ON")
            c.execute("PRAGMA busy_timeout=30000")
            self._local.conn = c
            with self._lock:
                self._conns.append(c)
        return c

    def close(self) -> None:
        with self._lock:
            for c in self._conns:
                try:
                    c.close()
                except sqlite3.Error:  # pragma: no cover
                    pass
            self._conns.clear()
        self._local = threading.local()

    @contextmanager
    def _tx(self) -> Iterator[sqlite3.Connection]:
        """One write transaction.

        Writers of this process queue on a lock, woken the moment it frees,
        instead of meeting in SQLite's busy handler, which sleeps in steps of
        up to 100 ms; the busy timeout remains for writers elsewhere.
        """
        c = self.conn()
        with self._wlock:
            c.execute("BEGIN IMMEDIATE")
            try:
                yield c
            except BaseException:
                c.execute("ROLLBACK")
                raise
            c.execute("COMMIT")

    def _write(self, sql: str, args: Iterable[Any] = ()) -> sqlite3.Cursor:
        """One statement in a transaction of its own."""
        with self._wlock:
            return self.conn().execute(sql, tuple(args))

    def ping(self) -> bool:
        """True if the database answers a query."""
        try:
            return self.conn().execute("SELECT 1").fetchone()[0] == 1
        except sqlite3.Error:
            return False

    # -- boards --------------------------------------------------------------------
    def add_board(self, instance: Instance, source: str, generator: dict | None = None,
                  origin: int | None = None) -> dict:
        """Store a board; return its row as a dict. ``origin``: the board an edited one came from."""
        doc = formats.to_native(instance)
        cur = self._write(
            "INSERT INTO boards (created, name, width, height, tiles, target_size, has_seed, source, generator, instance,"
            " origin) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (time.time(), instance.name, instance.board.width, instance.board.height, len(instance.tiles),
             len(instance.target), int(instance.has_seed), source, _dumps(generator), _dumps(doc), origin),
        )
        board_id = int(cur.lastrowid)
        self._remember(board_id, instance)
        return self.get_board(board_id)  # type: ignore[return-value]

    #: Boards with their records: the shortest plan (the oldest among equals) and whether it meets the bound.
    _BOARDS = (
        "SELECT *, (best_length IS NOT NULL AND COALESCE(lower_bound, -1) >= best_length) AS closed FROM"
        " (SELECT id, created, name, width, height, tiles, target_size, has_seed, source, generator, origin,"
        " lower_bound, (SELECT length FROM plans WHERE board_id = boards.id ORDER BY length, id LIMIT 1) AS best_length,"
        " (SELECT id FROM plans WHERE board_id = boards.id ORDER BY length, id LIMIT 1) AS best_plan_id FROM boards)"
    )

    def get_board(self, board_id: int) -> dict | None:
        row = self.conn().execute(f"{self._BOARDS} WHERE id = ?", (board_id,)).fetchone()
        return self._board(row) if row else None

    def _board(self, row: sqlite3.Row) -> dict:
        d = dict(row)
        d["has_seed"] = bool(d["has_seed"])
        d["closed"] = bool(d["closed"])
        d["generator"] = _loads(d["generator"])
        return d

    def board_document(self, board_id: int) -> dict | None:
        """The board's instance in the native format, as stored."""
        row = self.conn().execute("SELECT instance FROM boards WHERE id = ?", (board_id,)).fetchone()
        return json.loads(row[0]) if row else None

    def board_instance(self, board_id: int) -> Instance | None:
        """The board's instance, parsed (cached: boards never change)."""
        with self._lock:
            inst = self._instances.get(board_id)
            if inst is not None:
                self._instances.move_to_end(board_id)
                return inst
        doc = self.board_document(board_id)
        if doc is None:
            return None
        inst = formats.from_data(doc)
        self._remember(board_id, inst)
        return inst

    def cached_instance(self, board_id: int) -> Instance | None:
        """The board's instance if it is parsed already (never touches the database)."""
        with self._lock:
            return self._instances.get(board_id)

    def _remember(self, board_id: int, inst: Instance) -> None:
        with self._lock:
            self._instances[board_id] = inst
            while len(self._instances) > 256:
                self._instances.popitem(last=False)

    def list_boards(self, offset: int, limit: int, closed: bool | None = None) -> tuple[list[dict], int]:
        """A page of boards, oldest first; ``closed``: only those whose best plan meets (or does not) its bound."""
        c = self.conn()
        where, args = ("", ()) if closed is None else ("WHERE closed = ?", (int(closed),))
        rows = c.execute(f"{self._BOARDS} {where} ORDER BY id LIMIT ? OFFSET ?", (*args, limit, offset)).fetchall()
        total = c.execute(f"SELECT COUNT(*) FROM ({self._BOARDS} {where})", args).fetchone()[0]
        return [self._board(r) for r in rows], int(total)

    def delete_board(self, board_id: int) -> bool:
        """Delete a board, its jobs and its plans; True if it existed."""
        cur = self._write("DELETE FROM boards WHERE id = ?", (board_id,))
        with self._lock:
            self._instances.pop(board_id, None)
        return cur.rowcount > 0

    # -- plans ---------------------------------------------------------------------
    _PLAN_COLS = "id, board_id, created, name, length, source, planner, job_id, token_name"

    def add_plan(self, board_id: int, moves: str, source: str, name: str | None = None,
                 token_name: str | None = None, planner: str | None = None, job_id: int | None = None,
                 conn: sqlite3.Connection | None = None) -> tuple[dict, bool]:
        """Keep a replayed plan of a board; (its row, True) or, for moves kept already, (that row, False).

        The caller has replayed ``moves`` (the steps, each of which moves
        something) and seen them assemble the target: the store checks nothing.
        """
        def put(c: sqlite3.Connection) -> tuple[int, bool]:
            cur = c.execute(
                "INSERT OR IGNORE INTO plans (board_id, created, name, moves, length, source, planner, job_id,"
                " token_name) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (board_id, time.time(), name, moves, len(moves), source, planner, job_id, token_name))
            if cur.rowcount:
                return int(cur.lastrowid), True
            row = c.execute("SELECT id FROM plans WHERE board_id = ? AND moves = ?", (board_id, moves)).fetchone()
            return int(row[0]), False

        if conn is not None:
            plan_id, new = put(conn)
            return {"id": plan_id}, new
        with self._tx() as c:
            plan_id, new = put(c)
        return self.get_plan(board_id, plan_id, moves=False), new  # type: ignore[return-value]

    def get_plan(self, board_id: int, plan_id: int, moves: bool = True) -> dict | None:
        """One plan of a board, with its ``moves`` unless asked not to."""
        cols = self._PLAN_COLS + (", moves" if moves else "")
        row = self.conn().execute(f"SELECT {cols} FROM plans WHERE id = ? AND board_id = ?",
                                  (plan_id, board_id)).fetchone()
        return dict(row) if row else None

    def list_plans(self, board_id: int, offset: int, limit: int) -> tuple[list[dict], int]:
        """A page of a board's plans, shortest first (the oldest first among equals), without their moves."""
        c = self.conn()
        rows = c.execute(f"SELECT {self._PLAN_COLS} FROM plans WHERE board_id = ? ORDER BY length, id LIMIT ? OFFSET ?",
                         (board_id, limit, offset)).fetchall()
        total = c.execute("SELECT COUNT(*) FROM plans WHERE board_id = ?", (board_id,)).fetchone()[0]
        return [dict(r) for r in rows], int(total)

    def delete_plan(self, board_id: int, plan_id: int) -> bool:
        """Forget one plan of a board; True if it was there."""
        return self._write("DELETE FROM plans WHERE id = ? AND board_id = ?", (plan_id, board_id)).rowcount > 0

    def _keep_outcome(self, c: sqlite3.Connection, job_id: int, status: str, result: dict | None) -> None:
        """What a finished job teaches about its board's start: its plan, if solved, and its lower bound."""
        if not result:
            return
        job = c.execute("SELECT board_id, planner, start, token_name FROM jobs WHERE id = ?", (job_id,)).fetchone()
        if job is None or job["start"] is not None:  # a run from another start says nothing of the board's
            return
        bound = result.get("lower_bound")
        if isinstance(bound, int) and not isinstance(bound, bool):
            c.execute("UPDATE boards SET lower_bound = MAX(COALESCE(lower_bound, ?), ?) WHERE id = ?",
                      (bound, bound, job["board_id"]))
        if status == "solved" and result.get("verified") and isinstance(result.get("moves"), str):
            self.add_plan(job["board_id"], result["moves"], "job", planner=job["planner"], job_id=job_id,
                          token_name=job["token_name"], conn=c)

    # -- jobs ----------------------------------------------------------------------
    def add_job(
        self,
        board_id: int,
        planner: str,
        timeout_s: float,
        options: dict,
        start: list | None,
        max_nodes: int | None,
        max_queue: int,
        token_name: str | None = None,
        owner: str | None = None,
        max_active: int = 0,
    ) -> dict:
        """Queue a job, or raise QueueFull when ``max_queue`` jobs already wait.

        ``owner`` is who fair use counts the job against: with ``max_active``
        above 0, TooManyActive when that many of its jobs are queued or running.
        """
        with self._tx() as c:
            queued = c.execute("SELECT COUNT(*) FROM jobs WHERE status = 'queued'").fetchone()[0]
            if queued >= max_queue:
                raise QueueFull(queued, max_queue)
            if max_active > 0 and owner is not None:
                active = self.active_jobs(owner, c)
                if active >= max_active:
                    raise TooManyActive(active, max_active)
            cur = c.execute(
                "INSERT INTO jobs (board_id, planner, timeout_s, max_nodes, options, start, status, created,"
                " token_name, owner) VALUES (?, ?, ?, ?, ?, ?, 'queued', ?, ?, ?)",
                (board_id, planner, timeout_s, max_nodes, _dumps(options), _dumps(start), time.time(),
                 token_name, owner),
            )
        return self.get_job(int(cur.lastrowid))  # type: ignore[return-value]

    def active_jobs(self, owner: str, conn: sqlite3.Connection | None = None) -> int:
        """Queued or running jobs of ``owner``."""
        return int((conn or self.conn()).execute(
            "SELECT COUNT(*) FROM jobs WHERE owner = ? AND status IN ('queued', 'running')", (owner,)
        ).fetchone()[0])

    def get_job(self, job_id: int) -> dict | None:
        row = self.conn().execute("SELECT * FROM jobs WHERE id = ?", (job_id,)).fetchone()
        return self._job(row) if row else None

    def _job(self, row: sqlite3.Row) -> dict:
        d = dict(row)
        for key in ("options", "start", "worker", "progress", "result"):
            d[key] = _loads(d[key])
        d["cancel_requested"] = bool(d["cancel_requested"])
        return d

    def queue_position(self, job_id: int) -> int:
        """1 for the next job to start, 2 for the one after, ..."""
        return int(self.conn().execute(
            "SELECT COUNT(*) FROM jobs WHERE status = 'queued' AND id <= ?", (job_id,)
        ).fetchone()[0])

    def list_jobs(
        self, board_id: int | None, statuses: list[str] | None, offset: int, limit: int
    ) -> tuple[list[dict], int]:
        where, args = [], []
        if board_id is not None:
            where.append("board_id = ?")
            args.append(board_id)
        if statuses:
            where.append(f"status IN ({', '.join('?' * len(statuses))})")
            args.extend(statuses)
        clause = f"WHERE {' AND '.join(where)}" if where else ""
        c = self.conn()
        rows = c.execute(f"SELECT * FROM jobs {clause} ORDER BY id LIMIT ? OFFSET ?", (*args, limit, offset)).fetchall()
        total = c.execute(f"SELECT COUNT(*) FROM jobs {clause}", args).fetchone()[0]
        return [self._job(r) for r in rows], int(total)

    def board_jobs(self, board_id: int, statuses: Iterable[str]) -> list[int]:
        st = list(statuses)
        rows = self.conn().execute(
            f"SELECT id FROM jobs WHERE board_id = ? AND status IN ({', '.join('?' * len(st))})", (board_id, *st)
        ).fetchall()
        return [int(r[0]) for r in rows]

    def counts(self) -> dict[str, int]:
        """Jobs per status."""
        rows = self.conn().execute("SELECT status, COUNT(*) FROM jobs GROUP BY status").fetchall()
        out = {str(s): 0 for s in JOB_STATES}
        out.update({r[0]: int(r[1]) for r in rows})
        return out

    def claim_next(self, worker: dict | None = None) -> dict | None:
        """Move the oldest queued job to ``running`` (one more attempt) and return it."""
        with self._tx() as c:
            row = c.execute("SELECT id FROM jobs WHERE status = 'queued' ORDER BY id LIMIT 1").fetchone()
            if row is not None:
                c.execute(
                    "UPDATE jobs SET status = 'running', attempts = attempts + 1, started = ?, worker = ? WHERE id = ?",
                    (time.time(), _dumps(worker), row[0]),
                )
        return self.get_job(int(row[0])) if row is not None else None

    def cancel_requested(self, job_ids: Iterable[int]) -> set[int]:
        """Those of ``job_ids`` whose cancel was asked for (perhaps by another process)."""
        ids = list(job_ids)
        if not ids:
            return set()
        rows = self.conn().execute(
            f"SELECT id FROM jobs WHERE cancel_requested = 1 AND id IN ({', '.join('?' * len(ids))})", ids
        ).fetchall()
        return {int(r[0]) for r in rows}

    def set_worker(self, job_id: int, worker: dict) -> None:
        self._write("UPDATE jobs SET worker = ? WHERE id = ?", (_dumps(worker), job_id))

    def record_progress(self, job_id: int, report: dict) -> None:
        """Keep the latest progress on the job and a snapshot in the history."""
        now = time.time()
        snap = dict(report, at=now)
        with self._tx() as c:
            c.execute("UPDATE jobs SET progress = ? WHERE id = ? AND status = 'running'", (_dumps(snap), job_id))
            c.execute(
                "INSERT INTO progress (job_id, at, nodes, frontier, best_h, elapsed, phase, length)"
                " SELECT ?, ?, ?, ?, ?, ?, ?, ? WHERE EXISTS (SELECT 1 FROM jobs WHERE id = ?)",
                (job_id, now, report.get("nodes"), report.get("frontier"), report.get("best_h"),
                 report.get("elapsed"), report.get("phase"), report.get("length"), job_id),
            )

    def progress_history(self, job_id: int, limit: int = 1000) -> list[dict]:
        rows = self.conn().execute(
            "SELECT at, nodes, frontier, best_h, elapsed, phase, length FROM progress WHERE job_id = ? ORDER BY at LIMIT ?",
            (job_id, limit),
        ).fetchall()
        return [dict(r) for r in rows]

    def finish_job(self, job_id: int, status: str, reason: str | None, result: dict | None) -> bool:
        """Record a job's end state; False if it had already ended (or is gone)."""
        assert status in FINAL, status
        with self._tx() as c:
            cur = c.execute(
                "UPDATE jobs SET status = ?, reason = ?, result = ?, finished = ?, worker = NULL"
                " WHERE id = ? AND status IN ('queued', 'running')",
                (status, reason, _dumps(result), time.time(), job_id),
            )
            if cur.rowcount:
                self._keep_outcome(c, job_id, status, result)
        return cur.rowcount > 0

    def request_cancel(self, job_id: int) -> str | None:
        """Cancel a job: ``cancelled`` (it was queued), ``requested`` (it runs), or its final status."""
        with self._tx() as c:
            cur = c.execute(
                "UPDATE jobs SET status = 'cancelled', reason = 'cancelled before it started', finished = ?"
                " WHERE id = ? AND status = 'queued'",
                (time.time(), job_id),
            )
            if cur.rowcount:
                return "cancelled"
            cur = c.execute("UPDATE jobs SET cancel_requested = 1 WHERE id = ? AND status = 'running'", (job_id,))
            if cur.rowcount:
                return "requested"
            row = c.execute("SELECT status FROM jobs WHERE id = ?", (job_id,)).fetchone()
            return row[0] if row else None

    def requeue(self, job_id: int, count_attempt: bool = True) -> None:
        """Put a running job back in the queue (on shutdown, without using up an attempt)."""
        self._write(
            "UPDATE jobs SET status = 'queued', worker = NULL, progress = NULL, started = NULL,"
            f" attempts = attempts - {0 if count_attempt else 1} WHERE id = ? AND status = 'running'",
            (job_id,),
        )

    def recover(self) -> tuple[list[int], list[int]]:
        """After a restart: run interrupted jobs again once, fail those interrupted twice.

        Returns the ids put back in the queue and the ids marked failed.
        """
        with self._tx() as c:
            rows = c.execute("SELECT id, attempts, cancel_requested FROM jobs WHERE status = 'running'").fetchall()
            again, failed = [], []
            now = time.time()
            for job_id, attempts, cancel in rows:
                if cancel:
                    c.execute(
                        "UPDATE jobs SET status = 'cancelled', reason = 'cancelled; the service stopped meanwhile',"
                        " finished = ?, worker = NULL WHERE id = ?", (now, job_id))
                elif attempts >= MAX_ATTEMPTS:
                    c.execute(
                        "UPDATE jobs SET status = 'failed', reason = 'interrupted', finished = ?, worker = NULL"
                        " WHERE id = ?", (now, job_id))
                    failed.append(int(job_id))
                else:
                    c.execute(
                        "UPDATE jobs SET status = 'queued', worker = NULL, progress = NULL, started = NULL"
                        " WHERE id = ?", (job_id,))
                    again.append(int(job_id))
        return again, failed
