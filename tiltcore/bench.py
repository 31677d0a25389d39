"""Sweeps: planners x instance files -> one JSONL row per run (``tilt bench``).

A sweep is the cross product of instance files and planners at one timeout.
Each run is one planner on one instance in a process of its own
(:mod:`tiltcore.runner`: memory cap, hard deadline, stop request), either in
local worker processes or on a Dask cluster. Rows are appended to the output
file as whole lines, flushed and synced one by one, so a sweep stopped at
any point (Ctrl-C, ``kill``, a lost machine) loses at most the runs that were
in flight; running the same command again skips every run already in the
file and does the rest. A half-written last line (a kill in mid-write) is
dropped when the file is opened again.

A run's identity is the instance (file name and content digest), the
planner and the timeout: moving the instance folder or calling the command
from another directory does not redo anything, and a new timeout is a new
experiment kept beside the old one.
"""

from __future__ import annotations

import argparse
import errno
import fcntl
import hashlib
import json
import logging
import os
import re
import signal
import socket
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Sequence, TextIO

from . import formats, runner
from .model import Instance

#: Fields of a row that say which run it is (see the module docstring).
KEY_FIELDS = ("name", "digest", "planner", "timeout")
#: Result fields copied from a planner's result into a row.
RESULT_FIELDS = ("status", "moves", "length", "seconds", "nodes", "peak_mb", "verified", "reason")
#: Statuses that are facts about the instance whatever stopped the sweep.
VERDICTS = ("solved", "infeasible")
#: Instance file names as the paper's sets (and tilt generate --set) write them.
NAME_PATTERN = re.compile(
    r"^(?P<board>cave|maze)_(?P<target_size>\d+)_(?P<size>\d+)_(?P<extra>\d+)_(?P<glues>\d+)"
    r"_(?P<fixed>fixed|notfixed)_(?P<index>s?\d+)$"
)
#: Seconds between two looks at the cluster's size when filling a Dask window.
CLUSTER_LOOK = 5.0
#: Seconds between two looks (on a Dask worker) at the sweep's stop event.
REMOTE_STOP_POLL = 0.25


class BenchError(ValueError):
    """Bad input to a sweep: no instances, an unknown planner, a locked output file."""


# -- instances and their parameters ------------------------------------------------------


@dataclass
class Entry:
    """One instance file of a sweep, loaded, with the parameters its rows carry."""

    path: str
    instance: Instance
    digest: str
    params: dict


def find_instance_files(paths: Sequence[str]) -> tuple[list[Path], list[str]]:
    """Instance files named by ``paths`` (files, or folders searched for ``*.json``).

    Returns the files and notes about what was passed over. Manifests and
    other JSON files in a folder that are not instances are skipped; a file
    named explicitly must be an instance.
    """
    files: list[Path] = []
    notes: list[str] = []
    for p in paths:
        path = Path(p)
        if path.is_dir():
            found = sorted(q for q in path.rglob("*.json") if q.name != "manifest.json" and not q.name.startswith("."))
            if not found:
                notes.append(f"{p}: no *.json instance files in this folder")
            files.extend(found)
        elif path.is_file():
            files.append(path)
        else:
            raise BenchError(f"{p}: no such file or folder")
    seen: set[str] = set()
    unique = []
    for f in files:
        key = str(f.resolve())
        if key not in seen:
            seen.add(key)
            unique.append(f)
    return unique, notes


def instance_params(path: str | Path, instance: Instance) -> dict:
    """Parameters of an instance for its rows: from the file's meta, its name, the instance.

    Counts that the instance itself fixes (tiles, target size, extra tiles,
    seed, board extent) come from it; the generator's parameters (board type,
    size, glue count, index or seed, set) from ``meta`` if the generator
    recorded them, else from a file name of the paper's pattern.
    """
    stem = Path(path).stem
    meta = instance.meta or {}
    m = NAME_PATTERN.match(stem)
    named = m.groupdict() if m else {}
    b = instance.board
    board = meta.get("board_type") or named.get("board")
    size = meta.get("size") or (int(named["size"]) if named else max(b.width, b.height))
    glues = meta.get("glues") or (int(named["glues"]) if named else len(_labels(instance)))
    index = named.get("index") if named else None
    return {
        "board": board,
        "size": int(size),
        "width": b.width,
        "height": b.height,
        "target_size": len(instance.target),
        "extra": instance.extra_tiles,
        "tiles": len(instance.tiles),
        "glues": int(glues),
        "fixed": instance.has_seed,
        "index": index,
        "seed": meta.get("seed"),
        "set": meta.get("set") or Path(path).resolve().parent.name,
    }


def _labels(instance: Instance) -> set[str]:
    return {g for t in instance.tiles for g in t.glues if g is not None}


def load_entries(paths: Sequence[str]) -> tuple[list[Entry], list[str]]:
    """Load every instance file of a sweep; notes say which files in folders were not instances."""
    files, notes = find_instance_files(paths)
    explicit = {str(Path(p).resolve()) for p in paths if Path(p).is_file()}
    entries = []
    for f in files:
        data = f.read_bytes()
        try:
            inst = formats.loads(data, str(f))
        except formats.FormatError as e:
            if str(f.resolve()) in explicit:
                raise BenchError(str(e)) from None
            notes.append(f"skipped {f}: not an instance ({e.problem})")
            continue
        digest = "sha256:" + hashlib.sha256(data).hexdigest()[:16]
        entries.append(Entry(str(f), inst, digest, instance_params(f, inst)))
    return entries, notes


# -- the results file ----------------------------------------------------------------------


def row_key(row: dict) -> tuple:
    """The identity of a run (KEY_FIELDS); timeouts compare as floats."""
    return (row.get("name"), row.get("digest"), row.get("planner"), float(row.get("timeout") or 0))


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


# -- planning the runs ----------------------------------------------------------------------


@dataclass
class Run:
    """One run to do: an entry, a planner and the row fields known before it starts."""

    entry: Entry
    planner: str
    timeout: float
    base: dict = field(default_factory=dict)

    @property
    def key(self) -> tuple:
        return row_key(self.base)


def plan_runs(entries: Sequence[Entry], planner_names: Sequence[str], timeout: float) -> tuple[list[Run], list[str]]:
    """Every applicable (instance, planner) pair, instance by instance.

    Instance-major order means a sweep stopped early has compared all its
    planners on the same instances. Planners that cannot take an instance
    (``dfp`` without a seed) are left out and counted in the notes.
    """
    from . import planners

    specs = []
    for name in planner_names:
        try:
            specs.append(planners.get(name))
        except planners.PlannerError as e:
            raise BenchError(f"--planner: {e}") from None
    runs, skipped = [], {}
    for e in entries:
        for spec in specs:
            try:
                planners.check_applicable(spec, e.instance)
            except planners.PlannerError:
                skipped[spec.name] = skipped.get(spec.name, 0) + 1
                continue
            base = {"instance": e.path, "name": Path(e.path).stem, "digest": e.digest, **e.params,
                    "planner": spec.name, "timeout": float(timeout)}
            runs.append(Run(e, spec.name, float(timeout), base))
    notes = [f"{n} {name} runs left out: {name} needs a fixed seed tile" for name, n in skipped.items()]
    return runs, notes


def load_average() -> float | None:
    """This machine's load average over the last minute (runtimes mean little without it)."""
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:  # pragma: no cover
        return None


def make_row(run: Run, outcome: dict, worker: str | None = None, load: float | None = None) -> dict:
    """The JSONL row of a finished run: the instance's fields, the result, the process."""
    result = outcome.get("result") or {}
    row = dict(run.base)
    for k in RESULT_FIELDS:
        row[k] = result.get(k)
    row["status"] = outcome.get("status") or result.get("status")
    if outcome.get("reason") and not row.get("reason"):
        row["reason"] = outcome["reason"]
    row["wall_s"] = outcome.get("wall_s")
    # What the launcher saw of the process, when its report came before the result was taken.
    for k in ("cpu_s", "max_rss_mb", "exitcode", "killed"):
        if outcome.get(k) is not None:
            row[k] = outcome[k]
    row["worker"] = worker or socket.gethostname()
    row["load"] = load if load is not None else load_average()
    row["finished_at"] = round(time.time(), 3)
    return runner.finite(row)


def interrupted(outcome: dict, stopping: bool) -> bool:
    """True if a run's end says more about the sweep being stopped than about the instance.

    Such a run is not written, so the next start does it again. Runs whose
    process died of SIGINT (a Ctrl-C reaches the whole process group) count
    too, even before our own handler has seen the signal.
    """
    if outcome.get("status") == "cancelled" or outcome.get("exitcode") == -signal.SIGINT:
        return True
    return stopping and outcome.get("status") not in VERDICTS


def default_workers() -> int:
    """Local worker processes when none are asked for: cores - 1, at least 1."""
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        n = os.cpu_count() or 1
    return max(1, n - 1)


def default_max_mb(parallel: int) -> float:
    """Memory cap per run: three quarters of the machine's RAM shared by ``parallel`` runs."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**20
    except (ValueError, OSError):  # pragma: no cover
        total = 8192.0
    return max(256.0, min(0.75 * total / max(1, parallel), 16384.0))


# -- stopping ----------------------------------------------------------------------------------


class StopFlag:
    """Set by the first SIGINT or SIGTERM; a second SIGINT interrupts at once."""

    def __init__(self) -> None:
        self.event = threading.Event()
        self.signal: int | None = None
        self._old: dict[int, Any] = {}

    def __call__(self) -> bool:
        return self.event.is_set()

    def set(self, signum: int | None = None) -> None:
        self.signal = signum
        self.event.set()

    def install(self) -> "StopFlag":
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def restore(self) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old.clear()

    def _handle(self, signum: int, frame: Any) -> None:
        if self.event.is_set() and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.set(signum)


# -- progress --------------------------------------------------------------------------------


class Tally:
    """Solved and finished runs per planner, for the progress bar and the last line."""

    def __init__(self, planner_names: Sequence[str]):
        self.order = list(planner_names)
        self.done: dict[str, int] = {n: 0 for n in self.order}
        self.solved: dict[str, int] = {n: 0 for n in self.order}

    def add(self, row: dict) -> None:
        name = row.get("planner")
        if name not in self.done:
            self.order.append(name)
            self.done[name] = self.solved[name] = 0
        self.done[name] += 1
        self.solved[name] += row.get("status") == "solved"

    def text(self) -> str:
        return "  ".join(f"{n} {self.solved[n]}/{self.done[n]}" for n in self.order if self.done[n])


def progress_bar(total: int, initial: int, stream: TextIO, quiet: bool) -> Any:
    """A tqdm bar on ``stream`` (rare updates when it is not a terminal), or a stand-in."""
    if quiet:
        return _NoBar()
    from tqdm import tqdm

    tty = hasattr(stream, "isatty") and stream.isatty()
    return tqdm(total=total, initial=initial, file=stream, unit="run", desc="bench", dynamic_ncols=True,
                mininterval=0.2 if tty else 15.0, smoothing=0.05)


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass

    def set_postfix_str(self, s: str, refresh: bool = True) -> None:
        pass

    def write(self, s: str) -> None:
        pass

    def close(self) -> None:
        pass


# -- executing runs ------------------------------------------------------------------------------


#: A run that ended: the run, its outcome (Outcome.to_dict()), where it ran and that machine's load then.
Finished = tuple[Run, dict, str | None, float | None]


def run_local(runs: Sequence[Run], workers: int, max_mb: float | None, grace: float, stop: StopFlag) -> Iterator[Finished]:
    """Do ``runs`` in local processes, ``workers`` at a time; yield each as it ends."""
    launcher = runner.Launcher().start()
    try:
        if not launcher.wait_ready():
            raise BenchError("the run launcher did not start")
        tasks = (runner.Task(i, r.entry.instance, r.planner, r.timeout) for i, r in enumerate(runs))
        host = socket.gethostname()
        for i, outcome in runner.run_all(tasks, workers, max_mb=max_mb, grace=grace, launcher=launcher, stop=stop):
            yield runs[i], outcome.to_dict(), host, load_average()
    finally:
        launcher.stop()


def run_dask(runs: Sequence[Run], client: Any, max_mb: float | None, grace: float, stop: StopFlag) -> Iterator[Finished]:
    """Do ``runs`` on the Dask cluster behind ``client``; yield each as it ends.

    Only a window of about two runs per worker thread is submitted at a
    time, so a stopped sweep leaves little queued on the scheduler and runs
    go out in order. Stopping sets a cluster-wide event that the running
    tasks watch: their planners are cancelled within a second.
    """
    from distributed import Event, wait

    stop_name = f"tilt-bench-stop-{os.getpid()}-{time.time_ns()}"
    stop_event = Event(stop_name, client=client)
    todo = iter(enumerate(runs))
    pending: dict[Any, int] = {}
    window, looked = 2, 0.0
    exhausted = stopping = False
    try:
        while True:
            if not stopping and stop():
                stopping = True
                stop_event.set()
                queued = [f for f in pending if f.status == "pending"]
                client.cancel(queued)
                for f in queued:
                    del pending[f]
            now = time.monotonic()
            if now - looked > CLUSTER_LOOK:
                looked = now
                window = max(2, 2 * sum(client.nthreads().values()))
            while not (exhausted or stopping) and len(pending) < window:
                item = next(todo, None)
                if item is None:
                    exhausted = True
                    break
                i, r = item
                fut = client.submit(
                    run_remote, r.entry.instance, r.planner, r.timeout, max_mb=max_mb, grace=grace,
                    stop_event=stop_name, key=f"tilt-run-{r.planner}-{r.entry.digest[7:]}-{time.time_ns()}", pure=False,
                )
                pending[fut] = i
            if not pending:
                return
            try:
                done, _ = wait(list(pending), timeout=0.5, return_when="FIRST_COMPLETED")
            except TimeoutError:
                continue
            for fut in done:
                i = pending.pop(fut)
                if fut.status == "finished":
                    out = fut.result()
                    yield runs[i], out["outcome"], out.get("worker"), out.get("load")
                elif fut.status == "error" and not stopping:
                    exc = fut.exception()
                    print(f"tilt bench: {runs[i].entry.path} with {runs[i].planner}: not run ({type(exc).__name__}: {exc});"
                          " it is done on the next start", file=sys.stderr)
    finally:
        if pending:
            client.cancel(list(pending))
        try:
            stop_event.clear()
        except Exception:
            pass


# -- on a Dask worker ------------------------------------------------------------------------------


_launchers: dict[tuple[str, ...], runner.Launcher] = {}
_launchers_lock = threading.Lock()


def worker_launcher(preload: Sequence[str] = ()) -> runner.Launcher:
    """This process's launcher for runs (one per set of plugin modules), started once.

    The launcher asks Linux to kill it when the *thread* that started it
    ends, and Dask's task threads come and go; so it is started from a
    thread of its own that lives as long as the process.
    """
    key = tuple(preload)
    with _launchers_lock:
        lau = _launchers.get(key)
        if lau is not None and lau.alive:
            return lau
        box: list[runner.Launcher] = []
        started = threading.Event()

        def own() -> None:
            box.append(runner.Launcher(preload=key).start())
            started.set()
            threading.Event().wait()  # keep this thread, and so the launcher, alive

        threading.Thread(target=own, name="tilt-launcher-owner", daemon=True).start()
        started.wait()
        _launchers[key] = box[0]
        return box[0]


def dask_setup(worker: Any) -> None:
    """Dask preload hook (``dask worker --preload tiltcore.bench``): warm a launcher at start."""
    worker_launcher()


def _remote_stop(event_name: str | None) -> Callable[[], bool]:
    """A stop check for a run on a Dask worker: the named event, or the task no longer wanted."""
    from distributed import Event, get_worker
    from distributed.worker import thread_state

    event = Event(event_name) if event_name else None
    worker = get_worker()
    key = getattr(thread_state, "key", None)
    state = {"last": 0.0, "stop": False}

    def stop() -> bool:
        now = time.monotonic()
        if state["stop"] or now - state["last"] < REMOTE_STOP_POLL:
            return state["stop"]
        state["last"] = now
        try:
            if event is not None and event.is_set():
                state["stop"] = True
        except Exception:  # the scheduler is unreachable: the task will be lost anyway
            pass
        if key is not None:
            ts = worker.state.tasks.get(key)
            if ts is None or ts.state in ("cancelled", "released", "forgotten"):
                state["stop"] = True  # its client went away or cancelled it
        return state["stop"]

    return stop


def run_remote(
    instance: Instance,
    planner: str,
    timeout: float,
    *,
    options: dict | None = None,
    max_nodes: int | None = None,
    max_mb: float | None = None,
    grace: float = 3.0,
    preload: Sequence[str] = (),
    stop_event: str | None = None,
    topic: str | None = None,
    tag: Any = None,
) -> dict:
    """Do one run on the Dask worker this task landed on, in a process of its own.

    ``stop_event`` names a distributed Event that stops the run when set;
    with ``topic``, the run's start (``{"tag", "event": "started", "pid",
    "worker"}``) and its progress reports (``"event": "progress"``) are
    published with ``log_event`` for a client subscribed to the topic.
    Returns ``{"outcome": Outcome.to_dict(), "worker": address, "pid": pid}``.
    """
    from distributed import get_worker

    worker = get_worker()
    if max_mb is None:
        max_mb = default_max_mb(worker.state.nthreads)
    lau = worker_launcher(preload)
    stop = _remote_stop(stop_event)
    run = runner.PlannerRun(lau, instance, planner, timeout, options=options, max_nodes=max_nodes,
                            max_mb=max_mb, grace=grace)
    if stop():
        outcome = runner.Outcome("cancelled", runner._failed("cancelled", status="cancelled"), "cancelled")
        return {"outcome": outcome.to_dict(), "worker": worker.address, "pid": None, "load": load_average()}
    run.start()
    publish: Callable[[dict], None] | None = None
    if topic:
        def publish(msg: dict) -> None:
            worker.log_event(topic, {"tag": tag, **msg})

        publish({"event": "started", "pid": run.pid, "worker": worker.address})

    def on_progress(report: dict) -> None:
        if publish is not None:
            publish({"event": "progress", "progress": report})

    outcome = run.wait(on_progress, stop)
    return {"outcome": outcome.to_dict(), "worker": worker.address, "pid": run.pid, "load": load_average()}


def _ignore_sigint() -> Any:
    """Ignore SIGINT (from the main thread only); return the handler to restore, or None."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGINT, signal.SIG_IGN)


def dask_client(address: str, workers: int) -> tuple[Any, Any]:
    """A client of the scheduler at ``address``, or of a new LocalCluster for ``local``.

    Returns ``(client, cluster)``; ``cluster`` is None unless we made it.
    """
    from distributed import Client, LocalCluster

    if address == "local":
        # Worker processes started while SIGINT is ignored keep ignoring it, so a
        # Ctrl-C reaches only this process, which stops the runs in order.
        old = _ignore_sigint()
        try:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address=":0", memory_limit=0, silence_logs=logging.ERROR)
        finally:
            if old is not None:
                signal.signal(signal.SIGINT, old)
        return Client(cluster), cluster
    try:
        return Client(address, timeout=30), None
    except (OSError, TimeoutError) as e:
        raise BenchError(f"--dask: cannot reach the scheduler at {address} ({e})") from None


# -- the sweep ----------------------------------------------------------------------------------


@dataclass
class SweepReport:
    """What a sweep did: rows written now, rows found, runs left, whether it was stopped."""

    written: int = 0
    existing: int = 0
    left: int = 0
    stopped: bool = False
    tally: Tally | None = None


def sweep(
    instances: Sequence[str],
    planner_names: Sequence[str],
    timeout: float,
    out: str | Path,
    *,
    workers: int | None = None,
    dask: str | None = None,
    max_mb: float | None = None,
    grace: float = 3.0,
    quiet: bool = False,
    stream: TextIO | None = None,
    stop: StopFlag | None = None,
) -> SweepReport:
    """Run the sweep into ``out``, skipping the runs already there (see the module docstring)."""
    stream = stream or sys.stderr
    entries, notes = load_entries(instances)
    if not entries:
        raise BenchError("no instance files found in " + ", ".join(instances))
    runs, skip_notes = plan_runs(entries, planner_names, timeout)
    results = ResultsFile(out)
    have = results.open()
    try:
        for note in notes + skip_notes + results.notes:
            print(f"tilt bench: {note}", file=stream)
        done_keys = {row_key(r) for r in have}
        wanted = {r.key for r in runs}
        todo = [r for r in runs if r.key not in done_keys]
        tally = Tally(planner_names)
        for row in have:
            if row_key(row) in wanted:
                tally.add(row)
        report = SweepReport(existing=len(wanted & done_keys), tally=tally)
        stop = stop or StopFlag()
        workers = workers or default_workers()
        where = f"Dask at {dask}" if dask and dask != "local" else (
            f"a local Dask cluster of {workers} worker(s)" if dask else f"{workers} local worker process(es)")
        remote = bool(dask) and dask != "local"
        # On a remote cluster each worker sizes the cap to its own machine unless one is given.
        cap = max_mb if remote else (max_mb or default_max_mb(workers))
        print(f"tilt bench: {len(entries)} instances x {len(planner_names)} planners = {len(runs)} runs at {timeout:g} s;"
              f" {report.existing} already in {out}, {len(todo)} to do on {where}"
              + (f", up to {cap:.0f} MB each" if cap else ""), file=stream)
        if not todo:
            return report
        bar = progress_bar(len(runs), report.existing, stream, quiet)
        bar.set_postfix_str(tally.text(), refresh=False)
        client = cluster = None
        try:
            if dask:
                client, cluster = dask_client(dask, workers)
                finished = run_dask(todo, client, cap, grace, stop)
            else:
                finished = run_local(todo, workers, cap, grace, stop)
            for run, outcome, worker, load in finished:
                if interrupted(outcome, stop()):
                    if outcome.get("exitcode") == -signal.SIGINT:
                        stop.set(signal.SIGINT)
                    continue
                row = make_row(run, outcome, worker, load)
                results.append(row)
                report.written += 1
                tally.add(row)
                bar.set_postfix_str(tally.text(), refresh=False)
                bar.update(1)
        finally:
            bar.close()
            if client is not None:
                client.close()
            if cluster is not None:
                cluster.close()
        report.left = len(todo) - report.written
        report.stopped = stop()
        return report
    finally:
        results.close()


def main(args: argparse.Namespace) -> int:
    """``tilt bench``: run a sweep and say what is in the file now."""
    stop = StopFlag().install()
    try:
        rep = sweep(
            args.instances, args.planner, args.timeout, args.out, workers=args.workers, dask=args.dask,
            max_mb=args.max_mb, grace=getattr(args, "grace", 3.0), quiet=getattr(args, "quiet", False), stop=stop,
        )
    except BenchError as e:
        print(f"tilt bench: {e}", file=sys.stderr)
        return 2
    finally:
        stop.restore()
    tally = rep.tally.text() if rep.tally else ""
    if rep.stopped:
        print(f"tilt bench: stopped; {rep.written} rows written now, {rep.left} runs left;"
              f" run the same command again to do them. Solved so far: {tally}", file=sys.stderr)
        return 130
    print(f"tilt bench: done; {rep.written} rows written now, {rep.existing} were there. Solved: {tally or '-'}",
          file=sys.stderr)
    return 0
