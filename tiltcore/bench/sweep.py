"""Sweeps: planners x instance files -> one JSONL row per run (``tilt bench``).

A sweep is the cross product of instance files and planners at one timeout,
and at one node budget if it is given one: then a run does the same work on
any machine, the timeout only a cap (rows say ``capped`` where it cut a run).
Each run is one planner on one instance in a process of its own
(:mod:`tiltcore.runs`: memory cap, hard deadline, stop request), either in
local worker processes or on a Dask cluster. Rows are appended to the output
file as whole lines, flushed and synced one by one, so a sweep stopped at
any point (Ctrl-C, ``kill``, a lost machine) loses at most the runs that were
in flight; running the same command again skips every run already in the
file and does the rest. A half-written last line (a kill in mid-write) is
dropped when the file is opened again.

A run's identity is the instance (file name and content digest), the
planner, the timeout and the node budget: moving the instance folder or
calling the command from another directory does not redo anything, and a
new timeout or budget is a new experiment kept beside the old one.
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Sequence, TextIO

from ..result import VERDICTS, Status, finite
from ..runs import LocalPool, RunOutcome, Task, default_max_mb, run_all
from .instances import BenchError, Entry, load_entries
from .results import RESULT_FIELDS, ResultsFile, row_key

# -- planning the runs ----------------------------------------------------------------------


@dataclass
class Run:
    """One run to do: an entry, a planner and the row fields known before it starts."""

    entry: Entry
    planner: str
    timeout: float
    base: dict = field(default_factory=dict)
    max_nodes: int | None = None

    @property
    def key(self) -> tuple:
        return row_key(self.base)


def plan_runs(
    entries: Sequence[Entry], planner_names: Sequence[str], timeout: float, max_nodes: int | None = None,
) -> tuple[list[Run], list[str]]:
    """Every applicable (instance, planner) pair, instance by instance, at ``timeout`` and ``max_nodes``.

    Instance-major order means a sweep stopped early has compared all its
    planners on the same instances. Planners that cannot take an instance
    (``dfp`` without a seed) are left out and counted in the notes.
    """
    from .. import planners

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
            if max_nodes is not None:
                base["max_nodes"] = int(max_nodes)
            runs.append(Run(e, spec.name, float(timeout), base, max_nodes))
    notes = [f"{n} {name} runs left out: {name} needs a fixed seed tile" for name, n in skipped.items()]
    return runs, notes


def make_row(run: Run, outcome: RunOutcome) -> dict:
    """The JSONL row of a finished run: the instance's fields, the result, the process."""
    row = dict(run.base)
    for k in RESULT_FIELDS:
        row[k] = outcome.result.get(k)
    row["status"] = str(outcome.status)
    if outcome.reason and not row.get("reason"):
        row["reason"] = outcome.reason
    row["wall_s"] = outcome.wall_s
    # What the launcher saw of the process, when its report came before the result was taken.
    for k in ("cpu_s", "max_rss_mb", "exitcode", "killed"):
        if getattr(outcome, k) is not None:
            row[k] = getattr(outcome, k)
    row["worker"] = outcome.worker or socket.gethostname()
    row["load"] = outcome.load
    row["finished_at"] = round(time.time(), 3)
    return finite(row)


def interrupted(outcome: RunOutcome, stopping: bool) -> bool:
    """True if a run's end says more about the sweep being stopped than about the instance.

    Such a run is not written, so the next start does it again. Runs whose
    process died of SIGINT (a Ctrl-C reaches the whole process group) count
    too, even before our own handler has seen the signal.
    """
    if outcome.status == Status.CANCELLED or outcome.exitcode == -signal.SIGINT:
        return True
    return stopping and outcome.status not in VERDICTS


def default_workers() -> int:
    """Local worker processes when none are asked for: cores - 1, at least 1."""
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        n = os.cpu_count() or 1
    return max(1, n - 1)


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
        self.solved[name] += row.get("status") == Status.SOLVED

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


def finished_runs(runs: Sequence[Run], workers: int, dask: str | None, max_mb: float | None, grace: float,
                  stop: StopFlag, stream: TextIO, tls: str | None = None) -> Iterator[tuple[Run, RunOutcome]]:
    """Do ``runs`` in local processes or on the Dask cluster at ``dask`` (TLS certificates in ``tls``); yield each as it ends."""
    client = cluster = None
    if dask:
        from ..runs.cluster import ClusterError, DaskPool, connect, tls_security

        try:
            client, cluster = connect(dask, workers, security=tls_security(tls) if tls else None)
        except ClusterError as e:
            raise BenchError(f"--dask: {e}") from None
        pool: Any = DaskPool(client, max_mb=max_mb, grace=grace, per_thread=2, address=dask)
    else:
        pool = LocalPool(workers, max_mb=max_mb, grace=grace)
        if not pool.launcher.wait_ready():
            pool.close()
            raise BenchError("the run launcher did not start")

    def lost(i: int, reason: str) -> None:
        print(f"tilt bench: {runs[i].entry.path} with {runs[i].planner}: not run ({reason}); it is done on the next start",
              file=stream)

    try:
        tasks = (Task(i, r.entry.instance, r.planner, r.timeout, max_nodes=r.max_nodes) for i, r in enumerate(runs))
        for i, outcome in run_all(tasks, pool, on_lost=lost, stop=stop):
            yield runs[i], outcome
    finally:
        pool.close()
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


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
    dask_security: str | None = None,
    max_nodes: int | None = None,
) -> SweepReport:
    """Run the sweep into ``out``, skipping the runs already there (see the module docstring)."""
    stream = stream or sys.stderr
    planner_names = list(dict.fromkeys(planner_names))  # each planner once, in the order given
    entries, notes = load_entries(instances)
    if not entries:
        raise BenchError("no instance files found in " + ", ".join(instances))
    if max_nodes is not None and max_nodes < 1:
        raise BenchError("--nodes: must be at least 1")
    runs, skip_notes = plan_runs(entries, planner_names, timeout, max_nodes)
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
        at = f"{timeout:g} s" if max_nodes is None else f"{max_nodes:,} nodes (a cap of {timeout:g} s)"
        print(f"tilt bench: {len(entries)} instances x {len(planner_names)} planners = {len(runs)} runs at {at};"
              f" {report.existing} already in {out}, {len(todo)} to do on {where}"
              + (f", up to {cap:.0f} MB each" if cap else ""), file=stream)
        if not todo:
            return report
        bar = progress_bar(len(runs), report.existing, stream, quiet)
        bar.set_postfix_str(tally.text(), refresh=False)
        try:
            for run, outcome in finished_runs(todo, workers, dask, cap, grace, stop, stream, dask_security):
                if interrupted(outcome, stop()):
                    if outcome.exitcode == -signal.SIGINT:
                        stop.set(signal.SIGINT)
                    continue
                row = make_row(run, outcome)
                results.append(row)
                report.written += 1
                tally.add(row)
                bar.set_postfix_str(tally.text(), refresh=False)
                bar.update(1)
        finally:
            bar.close()
        report.left = len(todo) - report.written
        report.stopped = stop()
        return report
    finally:
        results.close()


def main(args: argparse.Namespace) -> int:
    """``tilt bench``: run a sweep and say what is in the file now."""
    from ..planners import DEFAULT_PLANNER

    stop = StopFlag().install()
    try:
        rep = sweep(
            args.instances, args.planner or [DEFAULT_PLANNER], args.timeout, args.out, workers=args.workers, dask=args.dask,
            max_mb=args.max_mb, grace=getattr(args, "grace", 3.0), quiet=getattr(args, "quiet", False), stop=stop,
            dask_security=getattr(args, "dask_security", None), max_nodes=getattr(args, "max_nodes", None),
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
