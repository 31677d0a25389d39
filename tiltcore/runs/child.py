"""What runs outside the owner: the launcher process and each run forked from it.

:func:`launcher_main` is the launcher's entry point (started by
:meth:`.launcher.Launcher.start` in a fresh Python); every run is an
``os.fork`` of it that goes through :func:`_child_main` and never returns.
None of this runs in the owner, so it is kept out of the owner-side modules.
"""

from __future__ import annotations

import ctypes
import gc
import os
import pickle
import resource
import select
import signal
import socket
import sys
import time
from multiprocessing.connection import Connection

from ..result import Progress, Status
from .protocol import _ended

#: Seconds the child waits between two looks for a stop request.
STOP_POLL = 0.02

_PR_SET_PDEATHSIG = 1


def die_with_parent(sig: int = signal.SIGKILL) -> None:
    """Ask Linux to send this process ``sig`` when the thread that started it ends (no-op elsewhere).

    Run it first thing in a child (or as a ``preexec_fn``): a child whose
    owner is killed then goes too, instead of living on unowned.
    """
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, sig, 0, 0, 0)
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass


def _vm_mb() -> float:
    """This process's virtual address space in MB."""
    try:
        with open("/proc/self/statm") as f:
            pages = int(f.read().split()[0])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError):  # pragma: no cover - not Linux
        return 0.0


def launcher_main(argv: list[str]) -> None:
    """Entry point of the launcher process (started by :meth:`Launcher.start`)."""
    fd, owner, warm, nice = int(argv[0]), int(argv[1]), argv[2] == "1", int(argv[3])
    preload = [m for m in (argv[4] if len(argv) > 4 else "").split(",") if m]
    sock = socket.socket(fileno=fd)
    die_with_parent()
    if os.getppid() != owner:
        os._exit(0)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the owner decides when we stop
    if nice:
        os.nice(nice)  # forking and every run it forks yield to the owner
    import importlib

    from .. import planners  # noqa: F401  (imported once, inherited by every run)

    seconds = 0.0
    if warm:  # before the plugins, which may be anything
        from ..warm import cores, warm as warm_up

        # every built-in planner, however long compiling takes: a kernel left
        # cold compiles inside a run's deadline, and a run killed there never
        # writes it to the cache, so every later run would compile it again
        def told(k: int, n: int, name: str) -> None:
            sock.send(pickle.dumps(("warming", k, n, name)))

        def say(line: str) -> None:
            print(f"tilt: {line}", file=sys.stderr, flush=True)

        try:
            seconds = warm_up(say=say, progress=told, processes=cores())
        except Exception:  # a planner that cannot warm only starts slower
            pass
    for name in preload:
        importlib.import_module(name)
    # Runs inherit everything loaded so far; frozen, the garbage collector of a
    # run neither walks it (time) nor touches its pages (copy-on-write memory).
    gc.collect()
    gc.freeze()
    me = os.getpid()
    sock.send(pickle.dumps(("ready", me, seconds)))
    children: dict[int, int] = {}
    while True:
        ready, _, _ = select.select([sock], [], [], 0.05)
        if ready:
            try:
                data, fds, _flags, _addr = socket.recv_fds(sock, 65536, 4)
            except OSError:
                data, fds = b"", []
            if not data:
                break
            msg = pickle.loads(data)
            if msg[0] == "quit":
                break
            if msg[0] == "run":
                token = msg[1]
                pid = os.fork()
                if pid == 0:
                    sock.close()
                    _child_main(fds[0], me)
                for f in fds:
                    os.close(f)
                children[pid] = token
                sock.send(pickle.dumps(("started", token, pid)))
        while children:
            try:
                pid, status, usage = os.wait4(-1, os.WNOHANG)
            except ChildProcessError:
                break
            if pid == 0:
                break
            token = children.pop(pid, None)
            code = os.waitstatus_to_exitcode(status)
            try:
                sock.send(pickle.dumps(("exit", token, pid, code, usage.ru_maxrss / 1024, usage.ru_utime + usage.ru_stime)))
            except OSError:
                pass
    for pid in children:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    for pid in children:
        try:
            os.waitpid(pid, 0)
        except ChildProcessError:
            pass
    os._exit(0)


def _child_main(fd: int, launcher: int) -> None:
    """Body of one forked run: apply the limits, solve, report; never returns."""
    code = 0
    conn: Connection | None = None
    try:
        die_with_parent()
        if os.getppid() != launcher:
            os._exit(3)
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        conn = Connection(fd)
        job = conn.recv()
        if job.get("cap_mb"):
            cap = int((_vm_mb() + job["cap_mb"]) * 2**20)
            resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
        conn.send(("result", _solve(conn, job)))
    except (EOFError, BrokenPipeError, ConnectionResetError):
        code = 4  # the owner went away
    except MemoryError:
        code = _report(conn, _ended(Status.BUDGET, "out of memory"))
    except BaseException as e:  # anything else still ends with a result
        code = _report(conn, _ended(Status.FAILED, f"{type(e).__name__}: {e}"))
    finally:
        os._exit(code)


def _report(conn: Connection | None, result: dict) -> int:
    try:
        if conn is not None:
            conn.send(("result", result))
        return 0
    except OSError:
        return 4


def _solve(conn: Connection, job: dict) -> dict:
    """Run the planner with stop and progress wired to the owner's socket."""
    from .. import planners

    state = {"stopped": False, "last": 0.0}
    ppid = os.getppid()

    def stop() -> bool:
        if state["stopped"]:
            return True
        now = time.monotonic()
        if now - state["last"] < STOP_POLL:
            return False
        state["last"] = now
        try:
            if conn.poll():
                conn.recv()
                state["stopped"] = True
        except (EOFError, OSError):
            state["stopped"] = True
        if os.getppid() != ppid:
            state["stopped"] = True
        return state["stopped"]

    def progress(p: Progress) -> None:
        try:
            conn.send(("progress", p.to_dict()))
        except OSError:
            os._exit(4)

    try:
        result = planners.solve(
            job["instance"], job["planner"], timeout=job["timeout"], max_nodes=job["max_nodes"],
            max_mb=job["budget_mb"], progress=progress, stop=stop, options=job["options"],
        )
    except planners.PlannerError as e:
        return _ended(Status.FAILED, str(e), planner=job["planner"])
    return result.to_dict()
