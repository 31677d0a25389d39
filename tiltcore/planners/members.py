"""Running a portfolio's members: one after another, or side by side in forked processes.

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
import resource
import time
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from multiprocessing.connection import wait as wait_any

from ..model import Instance
from ..result import Result, Status
from ..sim import verify
from .base import REGISTRY, Limits, PlannerError

#: Options of the variants a schedule may name as ``planner:variant``.
VARIANTS = {"multi": {"step_multi": True}, "spares": {"spares": True}}
#: Seconds a stopped member process may take to end before it is killed.
STOP_GRACE = 2.0
#: Seconds between two looks at the member processes.
POLL = 0.05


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
        sub = limits.sub(n)
        t0 = time.perf_counter()  # report
        result = run_member(instance, label, sub, options)
        runs.append(Run(label, result, sub.spent, time.perf_counter() - t0))  # report
        if runs[-1].verdict() or result.status == Status.CANCELLED:
            break
    return runs


def side_by_side(
    instance: Instance, plan: list[str], nodes: list[int | None], limits: Limits, options: dict, workers: int,
) -> tuple[list[Run], int]:
    """The members on up to ``workers`` processes at once: the runs :func:`in_turn` would make, in order,
    and the nodes of the runs beside them that were stopped or came too late to count."""
    ctx = multiprocessing.get_context("fork")
    done: dict[int, Run] = {}
    running: dict[int, tuple] = {}
    wasted = 0
    first = len(plan)  # the earliest member with a verdict so far
    nxt = 0
    try:
        while True:
            while len(running) < workers and nxt < min(first, len(plan)) and limits.check() is None:
                running[nxt] = _start(ctx, instance, plan[nxt], nodes[nxt], limits, options, workers)
                nxt += 1
            if all(k in done for k in range(min(first, nxt))) and (first < len(plan) or nxt == len(plan)):
                break
            if not running:
                break  # a limit ended the run
            if limits.check() is not None:  # the deadline or a cancel: what runs now ends with it
                for k in list(running):
                    done[k] = _stop(running.pop(k), plan[k])
                continue
            ready = wait_any([r[1] for r in running.values()], timeout=POLL)
            for k in [k for k, r in running.items() if r[1] in ready]:
                run = _finish(running.pop(k), plan[k])
                if k > first:
                    wasted += run.nodes
                    continue
                done[k] = run
                if run.verdict() or run.result.status == Status.CANCELLED:
                    first = k
                    for j in [j for j in running if j > k]:
                        wasted += _stop(running.pop(j), plan[j]).nodes
            limits.report(limits.spent + sum(r.nodes for r in done.values()), len(running), None,
                          "members: " + ", ".join(plan[k] for k in sorted(running)))
    finally:
        for k in list(running):
            _stop(running.pop(k), plan[k])
    runs = [done[k] for k in sorted(done) if k <= first]
    for run in runs:  # charged as in_turn's would be
        limits.charge(run.nodes)
        if run.extra.get("capped"):
            limits.mark_capped()
    return runs, wasted + sum(r.nodes for k, r in done.items() if k > first)


def _start(ctx, instance: Instance, label: str, nodes: int | None, limits: Limits, options: dict, workers: int):
    here, there = ctx.Pipe()
    timeout = limits.remaining() if limits.timed() else None
    proc = ctx.Process(target=_member_main, args=(there, instance, label, nodes, timeout, limits.max_mb / workers,
                                                  options, workers), daemon=True)
    proc.start()
    there.close()
    return proc, here, time.perf_counter()  # report


def _finish(entry, label: str) -> Run:
    proc, conn, t0 = entry
    try:
        d = conn.recv()
    except (EOFError, OSError):
        d = {"result": Result(Status.FAILED, reason=f"the member process ended ({proc.exitcode})").to_dict(),
             "spent": 0, "capped": False}
    proc.join(STOP_GRACE)
    conn.close()
    result = Result(**{**d["result"], "status": Status(d["result"]["status"])})
    return Run(label, result, int(d["spent"]), time.perf_counter() - t0, {"capped": d["capped"]})  # report


def _stop(entry, label: str) -> Run:
    """Ask a member process to stop, wait for its answer a little, kill it otherwise."""
    proc, conn, t0 = entry
    try:
        conn.send("stop")
        if conn.poll(STOP_GRACE):
            return _finish(entry, label)
    except (EOFError, OSError):
        pass
    proc.kill()
    proc.join()
    conn.close()
    return Run(label, Result(Status.CANCELLED, reason="stopped"), 0, time.perf_counter() - t0)  # report


def _member_main(conn: Connection, instance: Instance, label: str, nodes: int | None, timeout: float | None,
                 max_mb: float, options: dict, workers: int) -> None:
    """Body of a member process: its share of the address space, the member, its result down the pipe."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        used = _vm_bytes()
        resource.setrlimit(resource.RLIMIT_AS, (used + max(0, soft - used) // workers, hard))
    limits = Limits(timeout, nodes, max_mb, stop=conn.poll)
    try:
        result = run_member(instance, label, limits, options)
    except MemoryError:
        result = Result(Status.BUDGET, reason="out of memory")
    result.status = Status(result.status)
    try:
        conn.send({"result": result.to_dict(), "spent": limits.spent, "capped": limits.capped})
    finally:
        os._exit(0)


def _vm_bytes() -> int:
    """This process's address-space size (what RLIMIT_AS counts)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
