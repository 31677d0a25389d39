"""Running a portfolio's members: one after another, or side by side in forked processes or on a cluster.

Each member's node budget is fixed before any of them runs (:func:`budgets`),
so running them side by side changes when the answer comes, never which
one it is: the answer is that of the first member in schedule order with a
verdict (a plan, or a proof that there is none). Members after it are
stopped as soon as it has one; members before it are waited for. A member
process gets the deadline that is left, its share of the memory, and a
stop request through its pipe.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from multiprocessing.connection import wait as wait_any
from typing import Callable, ContextManager, Protocol

from ..model import Instance
from ..result import Result, Status
from ..sim import verify
from .base import REGISTRY, Limits, PlannerError, share_address_space

#: Options of the variants a schedule may name as ``planner:variant``.
VARIANTS = {"multi": {"step_multi": True}, "spares": {"spares": True}}
#: Seconds a stopped member process may take to end before it is killed.
STOP_GRACE = 2.0
#: Seconds between two looks at the member processes.
POLL = 0.05
#: How much lower (os.nice) a member runs than one before it in the schedule that still runs when
#: it starts: the earlier member's plan is the one that counts if it finds one, so its processes
#: (and the helpers its steps take, option workers) get the cores first and later members what
#: they leave. A niceness cannot be taken back, so a member keeps it when those before it end.
LATER_NICE = 10


@dataclass
class Run:
    """How one member ended: its result, the nodes it charged, its wall seconds."""

    label: str
    result: Result
    nodes: int
    seconds: float
    extra: dict = field(default_factory=dict)

    def verdict(self) -> bool:
        """True if the run settles the instance: a plan, or a proof that there is none."""
        return self.result.status in (Status.SOLVED, Status.INFEASIBLE)

    def settled(self, share: int | None) -> "Run":
        """This run as it is charged: one that ended on its share, exactly the share (its last chunk
        of work may pass it by a few nodes), so that what the members before a plan charge is
        known before they end (speculate.py)."""
        if share is not None and self.result.status == Status.BUDGET and self.nodes > share:
            self.nodes = share
        return self

    def row(self) -> dict:
        return {"planner": self.label, "status": str(self.result.status), "nodes": self.nodes,
                "seconds": round(self.seconds, 3)}


def budgets(plan: list[tuple[str, float]], total: int, budgeted: bool) -> list[int | None]:
    """Node budget of each member: its share of what the members before it leave.

    The last member, the complete search, gets the rest of a node budget,
    or without one (``budgeted`` False) everything up to the deadline (None).
    """
    out: list[int | None] = []
    left = total
    for k, (_, share) in enumerate(plan):
        if k == len(plan) - 1:
            out.append(left if budgeted else None)
        else:
            n = round(share * left)
            out.append(n)
            left -= n
    return out


#: Options that say where a solve's members run, not how.
WHERE = ("dask", "dask_security", "workers")


def member_options(options: dict) -> dict:
    """The solve's options as its members take them: without those that say where the members run."""
    return {k: v for k, v in options.items() if k not in WHERE}


#: Opens the members' runner on a cluster: ``(address, security folder, workers, max_mb, instance,
#: options)`` to a context manager that yields a :class:`Runner`. The run layer provides it
#: (tiltcore.runs, on import: it runs planners, so planners never import it).
ClusterOpener = Callable[[str, "str | None", int, float, Instance, dict], ContextManager["Runner"]]
_cluster_opener: ClusterOpener | None = None


def provide_cluster(opener: ClusterOpener) -> None:
    """Say how a solve's members reach a Dask cluster (called by tiltcore.runs when it is imported)."""
    global _cluster_opener
    _cluster_opener = opener


def cluster_runner(address: str, security: str | None, workers: int, max_mb: float, instance: Instance,
                   options: dict) -> ContextManager["Runner"]:
    """The members' runner on the Dask scheduler at ``address`` (``local``: a LocalCluster of ``workers``)."""
    if _cluster_opener is None:
        raise PlannerError("members on a cluster need the run layer: import tiltcore.runs first (tilt solve --dask does)")
    return _cluster_opener(address, security, workers, max_mb, instance, options)


def run_member(instance: Instance, label: str, limits: Limits, options: dict) -> Result:
    """``planner`` or ``planner:variant`` under ``limits``; failed if it cannot take the instance."""
    name, _, variant = label.partition(":")
    spec = REGISTRY[name]
    if spec.needs_seed and not instance.has_seed:
        return Result(Status.FAILED, reason="needs a seed")
    try:
        result = spec.fn(instance, limits, {**VARIANTS.get(variant, {}), **options})
    except PlannerError as e:
        return Result(Status.FAILED, reason=str(e))
    if result.status == Status.SOLVED and not verify(instance, result.moves):
        return Result(Status.FAILED, nodes=result.nodes, reason="internal error: the plan did not assemble the target")
    return result


def in_turn(instance: Instance, plan: list[str], nodes: list[int | None], limits: Limits, options: dict) -> list[Run]:
    """The members one after another in this process, up to the first verdict or a limit."""
    runs = []
    for label, n in zip(plan, nodes):
        if limits.check() is not None:
            break
        sub = limits.share(n)
        t0 = time.perf_counter()  # report
        result = run_member(instance, label, sub, options)
        runs.append(Run(label, result, sub.spent, time.perf_counter() - t0).settled(n))  # report
        limits.charge(runs[-1].nodes - sub.spent)  # sub charged what it spent as it went
        if runs[-1].verdict() or result.status == Status.CANCELLED:
            break
    return runs


#: Told of a plan that will count if the members before it end at their shares: ``(run, the runs
#: before it that have ended, the nodes they will all have charged with it)`` (speculate.py).
AnsweredFn = Callable[[Run, list[Run], int], None]


def side_by_side(
    instance: Instance, plan: list[str], nodes: list[int | None], limits: Limits, runner: "Runner",
    answered: AnsweredFn | None = None,
) -> tuple[list[Run], int]:
    """The members on ``runner`` (forked processes, or a cluster), as many at once as it has room for:
    the runs :func:`in_turn` would make, in order, and the nodes of the runs beside them that were
    stopped or came too late to count. ``answered`` hears of a plan found while members before it
    still run."""
    done: dict[int, Run] = {}
    wasted = 0
    first = len(plan)  # the earliest member with a verdict so far
    nxt = 0
    try:
        while True:
            while runner.room() > 0 and nxt < min(first, len(plan)) and limits.check() is None:
                runner.start(nxt, plan[nxt], nodes[nxt], limits.remaining() if limits.timed() else None)
                nxt += 1
            if all(k in done for k in range(min(first, nxt))) and (first < len(plan) or nxt == len(plan)):
                break
            if not runner.running:
                if nxt < min(first, len(plan)) and limits.check() is None:
                    # no room where the runner runs them (a cluster busy with other
                    # work): the next member runs here, as in_turn would run it
                    done[nxt] = run_here(instance, plan[nxt], nodes[nxt], limits, runner.options).settled(nodes[nxt])
                    if done[nxt].verdict() or done[nxt].result.status == Status.CANCELLED:
                        first = nxt
                    nxt += 1
                    continue
                break  # a limit ended the run
            end = limits.check()
            if end is not None:  # the deadline or a cancel: what runs now ends with it, as the same status
                for k in list(runner.running):
                    done[k] = runner.stop(k)
                    if done[k].result.status == Status.CANCELLED:
                        done[k].result.status = end
                continue
            for k, run in runner.wait(POLL):
                if k > first:
                    wasted += run.nodes
                    continue
                done[k] = run.settled(nodes[k])
                if run.verdict() or run.result.status == Status.CANCELLED:
                    first = k
                    for j in [j for j in runner.running if j > k]:
                        wasted += runner.stop(j).nodes
                    if answered is not None and run.result.status == Status.SOLVED and runner.running:
                        ended = [done[i] for i in range(k) if i in done]
                        answered(run, ended, sum(done[i].nodes if i in done else nodes[i] for i in range(k + 1)))
            limits.report(limits.spent + sum(r.nodes for r in done.values()), len(runner.running), None,
                          "members: " + ", ".join(plan[k] for k in sorted(runner.running)))
    finally:
        for k in list(runner.running):
            runner.stop(k)
    runs = [done[k] for k in sorted(done) if k <= first]
    for run in runs:  # charged as in_turn's would be
        limits.charge(run.nodes)
        if run.extra.get("capped"):
            limits.mark_capped()
    return runs, wasted + sum(r.nodes for k, r in done.items() if k > first)


def run_here(instance: Instance, label: str, nodes: int | None, limits: Limits, options: dict) -> Run:
    """One member in this process, its nodes left for the caller to charge (see side_by_side)."""
    sub = limits.apart(nodes)
    t0 = time.perf_counter()  # report
    result = run_member(instance, label, sub, options)
    return Run(label, result, sub.spent, time.perf_counter() - t0, {"capped": sub.capped})  # report


class Runner(Protocol):
    """Where :func:`side_by_side` runs members: ``running`` maps member index to label;
    ``options`` are those the members get."""

    running: dict[int, str]
    options: dict

    def room(self) -> int:
        """How many more members may start now."""

    def start(self, k: int, label: str, nodes: int | None, timeout: float | None) -> None:
        """Start member ``k`` with its node budget and the time that is left."""

    def wait(self, timeout: float) -> list[tuple[int, Run]]:
        """The members that ended within ``timeout`` seconds, as runs."""

    def stop(self, k: int) -> Run:
        """Stop member ``k``: how it ended (cancelled, if it gave no answer in time)."""


class Forked:
    """Members on up to ``workers`` processes forked from this one, each with its share of the memory."""

    def __init__(self, instance: Instance, options: dict, max_mb: float, workers: int):
        self.instance, self.options, self.max_mb, self.workers = instance, options, max_mb, workers
        self.ctx = multiprocessing.get_context("fork")
        self.running: dict[int, str] = {}
        self.procs: dict[int, tuple] = {}

    def room(self) -> int:
        return self.workers - len(self.running)

    def start(self, k: int, label: str, nodes: int | None, timeout: float | None) -> None:
        here, there = self.ctx.Pipe()
        nice = LATER_NICE if any(j < k for j in self.running) else 0
        args = (there, self.instance, label, nodes, timeout, self.max_mb / self.workers, self.options, self.workers,
                nice)
        # not a daemon: an incremental member forks helpers of its own (steps_ahead.py); stop() ends it
        proc = self.ctx.Process(target=_member_main, args=args)
        proc.start()
        there.close()
        self.running[k] = label
        self.procs[k] = (proc, here, time.perf_counter())  # report

    def wait(self, timeout: float) -> list[tuple[int, Run]]:
        ready = wait_any([p[1] for p in self.procs.values()], timeout=timeout)
        return [(k, self._finish(k)) for k in [k for k, p in self.procs.items() if p[1] in ready]]

    def _finish(self, k: int) -> Run:
        label = self.running.pop(k)
        proc, conn, t0 = self.procs.pop(k)
        try:
            d = conn.recv()
        except (EOFError, OSError):
            d = {"result": Result(Status.FAILED, reason=f"the member process ended ({proc.exitcode})").to_dict(),
                 "spent": 0, "capped": False}
        proc.join(STOP_GRACE)
        conn.close()
        result = Result.from_dict(d["result"])
        return Run(label, result, int(d["spent"]), time.perf_counter() - t0, {"capped": d["capped"]})  # report

    def stop(self, k: int) -> Run:
        """Ask the member's process to stop, wait for its answer a little, kill it otherwise."""
        proc, conn, t0 = self.procs[k]
        try:
            conn.send("stop")
            if conn.poll(STOP_GRACE):
                return self._finish(k)
        except (EOFError, OSError):
            pass
        proc.kill()
        proc.join()
        conn.close()
        del self.procs[k]
        label = self.running.pop(k)
        return Run(label, Result(Status.CANCELLED, reason="stopped"), 0, time.perf_counter() - t0)  # report


def _member_main(conn: Connection, instance: Instance, label: str, nodes: int | None, timeout: float | None,
                 max_mb: float, options: dict, workers: int, nice: int) -> None:
    """Body of a member process: its share of the address space and its niceness, the member (which may
    take ``workers`` processes), its result down the pipe."""
    share_address_space(workers)
    if nice:
        try:
            os.nice(nice)
        except OSError:
            pass  # where niceness cannot be raised, the member runs as the others do
    limits = Limits(timeout, nodes, max_mb, stop=conn.poll)
    try:
        result = run_member(instance, label, limits, {**options, "workers": workers})
    except MemoryError:
        result = Result(Status.BUDGET, reason="out of memory")
    result.status = Status(result.status)
    try:
        conn.send({"result": result.to_dict(), "spent": limits.spent, "capped": limits.capped})
    finally:
        os._exit(0)

