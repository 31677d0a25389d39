"""One planner run on one instance in an isolated child process.

Every run gets a process of its own, with an address-space cap, a hard
deadline (killed at ``timeout + grace``), a stream of progress reports and a
stop request that ends it within a second. The local pool, Dask workers,
``tilt bench`` and the service all run planners through this, so a planner
that crashes, runs out of memory or ignores its deadline costs one run,
never the caller.

Forking a fresh Python for every run would spend seconds loading numba's
compiled kernels each time, so runs are forked from a *launcher*: one
single-threaded helper process that imports the planners, runs each once on
a tiny instance (loading every kernel) and then only forks. The launcher
talks to its owner over a Unix socket pair; each run talks over its own
socket pair, whose far end the launcher hands to the forked child.

Messages (pickled tuples):

- owner -> launcher: ``("run", token)`` with the run's socket attached;
  ``("quit",)``.
- launcher -> owner: ``("ready", pid, warm_seconds)``, ``("started", token,
  pid)``, ``("exit", token, pid, exitcode, max_rss_mb, cpu_s)``.
- owner -> child: the job (a dict), later ``"stop"``.
- child -> owner: ``("progress", {...})`` about twice a second, then
  ``("result", Result.to_dict())``.
"""

from __future__ import annotations

import ctypes
import gc
import itertools
import os
import pickle
import resource
import select
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import asdict, dataclass
from multiprocessing.connection import Connection
from multiprocessing.connection import wait as wait_any
from typing import Any, Callable, Iterable

from ..model import Instance
from ..result import Progress, Result, Status, finite

#: Seconds between a stop request and a hard kill if the planner has not stopped.
CANCEL_GRACE = 0.5
#: Seconds the owner waits for the launcher's exit report after a run's socket closed.
EXIT_REPORT_WAIT = 1.0
#: Seconds the child waits between two looks for a stop request.
STOP_POLL = 0.02

_PR_SET_PDEATHSIG = 1


class RunnerError(RuntimeError):
    """The launcher could not be started or stopped answering."""


@dataclass
class RunOutcome:
    """How a run ended: the planner's result, or what happened to its process.

    ``status`` is the planner's (one of :data:`tiltcore.result.RUN_ENDS`);
    ``result`` is its :class:`~tiltcore.result.Result` as a dict; ``killed``
    says why the run's process was killed (``deadline`` or ``cancel``), if it
    was. ``pid``, ``worker`` (host name or Dask address) and ``load`` (that
    machine's load average then) say where it ran.
    """

    status: Status
    result: dict
    reason: str | None = None
    exitcode: int | None = None
    killed: str | None = None
    max_rss_mb: float | None = None
    cpu_s: float | None = None
    wall_s: float = 0.0
    pid: int | None = None
    worker: str | None = None
    load: float | None = None

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "RunOutcome":
        return cls(**{**d, "status": Status(d["status"])})

    @classmethod
    def ended(cls, status: Status, reason: str, **fields: Any) -> "RunOutcome":
        """An outcome for a run that never reported a result of its own."""
        return cls(Status(status), _ended(status, reason), reason, **fields)

    def process(self) -> dict:
        """What is known of the run's process, for a job's stored result."""
        return {"pid": self.pid, "worker": self.worker, "exitcode": self.exitcode, "killed": self.killed,
                "max_rss_mb": self.max_rss_mb, "cpu_s": self.cpu_s, "wall_s": self.wall_s}


@dataclass
class _Exit:
    pid: int
    exitcode: int
    max_rss_mb: float
    cpu_s: float


def _ended(status: Status, reason: str, **fields: Any) -> dict:
    """The result dict of a run that produced none of its own."""
    return Result(Status(status), reason=reason, **fields).to_dict()


def load_average() -> float | None:
    """This machine's load average over the last minute (runtimes mean little without it)."""
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:  # pragma: no cover
        return None


def _set_pdeathsig() -> None:
    """Ask Linux to kill this process when its parent dies (no-op elsewhere)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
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


def describe_exit(exitcode: int | None) -> str:
    """A reason for a child that ended without reporting a result."""
    if exitcode is None:
        return "worker process vanished without reporting a result"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        if -exitcode == signal.SIGKILL:
            return f"worker process killed ({name}): out of memory or killed from outside"
        return f"worker process crashed ({name})"
    return f"worker process exited with code {exitcode} before reporting a result"


# -- the launcher, owner side -----------------------------------------------------------


class Launcher:
    """Owner's handle on a launcher process that forks one child per run.

    Methods are safe to call from several threads; one thread polling is the
    usual use. ``nice`` lowers the priority of every run so the owner (say,
    the API) stays responsive while runs use all cores. ``preload`` names
    modules the launcher imports first: planner plugins that register more
    planners. The launcher sees the owner's ``sys.path``.
    """

    def __init__(self, warm: bool = True, nice: int = 0, preload: Iterable[str] = (), ready_timeout: float = 600.0):
        self.warm = warm
        self.nice = nice
        self.preload = [m for m in preload if m]
        self.ready_timeout = ready_timeout
        self.host = socket.gethostname()
        self.pid: int | None = None
        self.warm_seconds: float | None = None
        self._proc: subprocess.Popen | None = None
        self._sock: socket.socket | None = None
        self._ready = False
        self._dead = False
        self._started: dict[int, int] = {}
        self._exits: dict[int, _Exit] = {}
        self._forgotten: set[int] = set()
        self._lock = threading.RLock()

    def start(self) -> "Launcher":
        """Start the launcher process; it warms up in the background."""
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        env = dict(os.environ)
        # Runs are single-threaded; pools of BLAS threads would only cost memory.
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
            env.setdefault(var, "1")
        env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
        code = "import sys; from tiltcore.runs.process import launcher_main; launcher_main(sys.argv[1:])"
        args = [str(theirs.fileno()), str(os.getpid()), "1" if self.warm else "0", str(self.nice), ",".join(self.preload)]
        self._proc = subprocess.Popen(
            [sys.executable, "-c", code, *args], pass_fds=[theirs.fileno()], env=env, stdin=subprocess.DEVNULL,
        )
        theirs.close()
        self._sock = ours
        self._sock.setblocking(False)
        self.pid = self._proc.pid
        return self

    # -- messages -------------------------------------------------------------------
    def fileno(self) -> int:
        """The control socket, for waiting on it alongside runs."""
        if self._sock is None:
            raise RunnerError("launcher not started")
        return self._sock.fileno()

    def poll(self) -> None:
        """Read every pending message from the launcher (never blocks)."""
        with self._lock:
            if self._sock is None or self._dead:
                return
            while True:
                try:
                    data = self._sock.recv(65536)
                except BlockingIOError:
                    break
                except OSError:
                    data = b""
                if not data:
                    self._dead = True
                    break
                self._handle(pickle.loads(data))
            if self._proc is not None and self._proc.poll() is not None:
                self._dead = True

    def _handle(self, msg: tuple) -> None:
        kind = msg[0]
        if kind == "ready":
            self._ready = True
            self.warm_seconds = msg[2]
        elif kind == "started":
            self._started[msg[1]] = msg[2]
        elif kind == "exit":
            _, token, pid, code, rss, cpu = msg
            if token in self._forgotten:
                self._forgotten.discard(token)
            else:
                self._exits[token] = _Exit(pid, code, rss, cpu)

    @property
    def ready(self) -> bool:
        """True once the launcher has warmed up and accepts runs."""
        self.poll()
        return self._ready and not self._dead

    @property
    def alive(self) -> bool:
        self.poll()
        return self._proc is not None and not self._dead

    def wait_ready(self, timeout: float | None = None) -> bool:
        """Block until the launcher is ready (or dead, or ``timeout`` passes)."""
        end = time.monotonic() + (self.ready_timeout if timeout is None else timeout)
        while not self.ready:
            if not self.alive or time.monotonic() > end:
                return False
            wait_any([self._sock], 0.05)
        return True

    def launch(self, token: int, timeout: float = 10.0) -> tuple[int, Connection]:
        """Fork a child for run ``token``; return its pid and the socket to it."""
        if not self.wait_ready():
            raise RunnerError("the run launcher is not running" if not self.alive else "the run launcher did not get ready")
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
        with self._lock:
            try:
                socket.send_fds(self._sock, [pickle.dumps(("run", token))], [theirs.fileno()])
            except OSError as e:
                ours.close()
                raise RunnerError(f"the run launcher stopped answering ({e})") from None
            finally:
                theirs.close()
        end = time.monotonic() + timeout
        while token not in self._started:
            self.poll()
            if token in self._started:
                break
            if self._dead or time.monotonic() > end:
                ours.close()
                raise RunnerError("the run launcher did not start the run")
            wait_any([self._sock], 0.05)
        with self._lock:
            pid = self._started.pop(token)
        return pid, Connection(ours.detach())

    def exit_of(self, token: int) -> _Exit | None:
        """The launcher's report of how run ``token``'s process ended, once known."""
        self.poll()
        with self._lock:
            return self._exits.pop(token, None)

    def forget(self, token: int) -> None:
        """Drop run ``token``'s exit report, now or when it comes."""
        with self._lock:
            if self._exits.pop(token, None) is None:
                self._forgotten.add(token)

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the launcher; it kills whatever runs it still has."""
        with self._lock:
            if self._sock is not None:
                try:
                    self._sock.send(pickle.dumps(("quit",)))
                except OSError:
                    pass
            if self._proc is not None:
                try:
                    self._proc.wait(timeout)
                except subprocess.TimeoutExpired:
                    self._proc.kill()
                    self._proc.wait()
            if self._sock is not None:
                self._sock.close()
            self._sock, self._dead = None, True


# -- one run, owner side ----------------------------------------------------------------

_tokens = itertools.count(1)


class PlannerRun:
    """One planner run in its own process: start, poll, cancel, kill.

    ``max_mb`` caps the memory a run may take beyond the launcher's own
    footprint (its address space is limited to that much more); the planner
    gets 85 % of it as its budget so it stops with ``budget`` before the cap
    hits. The owner kills the run at ``timeout + grace`` seconds.
    """

    def __init__(
        self,
        launcher: Launcher,
        instance: Instance,
        planner: str,
        timeout: float,
        *,
        options: dict | None = None,
        max_nodes: int | None = None,
        max_mb: float | None = None,
        grace: float = 3.0,
    ):
        self.launcher = launcher
        self.token = next(_tokens)
        self.job = {
            "instance": instance, "planner": planner, "timeout": float(timeout),
            "options": dict(options or {}), "max_nodes": max_nodes,
            "cap_mb": max_mb, "budget_mb": 0.85 * max_mb if max_mb else None,
        }
        self.timeout = float(timeout)
        self.grace = grace
        self.pid: int | None = None
        self.outcome: RunOutcome | None = None
        self.started_at: float | None = None
        self._conn: Connection | None = None
        self._result: dict | None = None
        self._eof_at: float | None = None
        self._cancel_at: float | None = None

    @property
    def done(self) -> bool:
        return self.outcome is not None

    @property
    def cancelling(self) -> bool:
        return self._cancel_at is not None

    def start(self) -> "PlannerRun":
        """Fork the child and hand it the job."""
        self.pid, self._conn = self.launcher.launch(self.token)
        self.started_at = time.monotonic()
        try:
            self._conn.send(self.job)
        except OSError:
            self._eof_at = time.monotonic()
        return self

    def handles(self) -> list:
        """What to wait on (with multiprocessing.connection.wait) for news of this run."""
        return [self._conn] if self._conn is not None and not self.done else []

    def poll(self) -> list[dict]:
        """Progress reports since the last poll; ends the run when it is over."""
        if self.done or self._conn is None:
            return []
        reports: list[dict] = []
        while self._eof_at is None:
            try:
                if not self._conn.poll():
                    break
                kind, body = self._conn.recv()
            except (EOFError, OSError):
                self._eof_at = time.monotonic()
                break
            if kind == "progress":
                reports.append(body)
            elif kind == "result":
                self._result = body
        now = time.monotonic()
        if self._result is not None:
            self._finish(self._result["status"], self._result, self._result.get("reason"))
        elif self._eof_at is not None:
            info = self.launcher.exit_of(self.token)
            if info is not None or now - self._eof_at > EXIT_REPORT_WAIT:
                code = info.exitcode if info else None
                if self._cancel_at is not None:
                    self._finish(Status.CANCELLED, _ended(Status.CANCELLED, "cancelled"), "cancelled", info)
                else:
                    reason = describe_exit(code)
                    self._finish(Status.FAILED, _ended(Status.FAILED, reason), reason, info)
        elif now > self.started_at + self.timeout + self.grace:
            self.kill()
            reason = f"killed at the deadline ({self.timeout:g} s + {self.grace:g} s grace): the planner did not stop"
            self._finish(Status.TIMEOUT, _ended(Status.TIMEOUT, reason, seconds=now - self.started_at), reason, killed="deadline")
        elif self._cancel_at is not None and now > self._cancel_at + CANCEL_GRACE:
            self.kill()
            self._finish(Status.CANCELLED, _ended(Status.CANCELLED, "cancelled"), "cancelled; killed", killed="cancel")
        return reports

    def cancel(self) -> None:
        """Ask the planner to stop; the run is killed if it has not within CANCEL_GRACE."""
        if self.done or self._cancel_at is not None:
            return
        self._cancel_at = time.monotonic()
        try:
            if self._conn is not None:
                self._conn.send("stop")
        except OSError:
            pass

    def kill(self) -> None:
        """Kill the child at once (SIGKILL) if it may still be running."""
        if self.pid and self._eof_at is None and not self.done:
            try:
                os.kill(self.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass

    def _finish(self, status: Status | str, result: dict, reason: str | None, info: _Exit | None = None, killed: str | None = None) -> None:
        if info is None and killed is None:
            info = self.launcher.exit_of(self.token)
        if info is None:
            self.launcher.forget(self.token)
        wall = time.monotonic() - (self.started_at or time.monotonic())
        self.outcome = RunOutcome(
            Status(status), finite(result), reason, info.exitcode if info else None, killed,
            info.max_rss_mb if info else None, info.cpu_s if info else None, round(wall, 4), self.pid,
            self.launcher.host, load_average(),
        )
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    def wait(self, on_progress: Callable[[dict], None] | None = None, stop: Callable[[], bool] | None = None) -> RunOutcome:
        """Block until the run ends, passing progress on and honouring ``stop``."""
        while not self.done:
            handles = self.handles()
            if handles:
                wait_any(handles, 0.05)
            for p in self.poll():
                if on_progress:
                    on_progress(p)
            if stop is not None and not self.cancelling and stop():
                self.cancel()
        assert self.outcome is not None
        return self.outcome


_default: Launcher | None = None
_default_lock = threading.Lock()


def default_launcher() -> Launcher:
    """A process-wide launcher, started on first use and stopped at exit."""
    global _default
    with _default_lock:
        if _default is None or not _default.alive:
            import atexit

            _default = Launcher().start()
            atexit.register(_default.stop)
        return _default


def run(
    instance: Instance,
    planner: str,
    timeout: float,
    *,
    options: dict | None = None,
    max_nodes: int | None = None,
    max_mb: float | None = None,
    grace: float = 3.0,
    on_progress: Callable[[dict], None] | None = None,
    stop: Callable[[], bool] | None = None,
    launcher: Launcher | None = None,
) -> RunOutcome:
    """Run ``planner`` on ``instance`` in a child process and wait for the outcome.

    Parameters
    ----------
    instance, planner, timeout, options, max_nodes
        What :func:`tiltcore.planners.solve` takes.
    max_mb : float, optional
        Memory cap of the run's process beyond the launcher's own footprint.
    grace : float
        Seconds past ``timeout`` before the process is killed.
    on_progress, stop : callable, optional
        Receive progress dicts; return True to cancel the run.
    launcher : Launcher, optional
        The launcher to fork from (a process-wide one by default).

    Returns
    -------
    RunOutcome
        The planner's result, or what ended its process.
    """
    r = PlannerRun(
        launcher or default_launcher(), instance, planner, timeout,
        options=options, max_nodes=max_nodes, max_mb=max_mb, grace=grace,
    )
    return r.start().wait(on_progress, stop)


# -- the launcher process ---------------------------------------------------------------


def launcher_main(argv: list[str]) -> None:
    """Entry point of the launcher process (started by :meth:`Launcher.start`)."""
    fd, owner, warm, nice = int(argv[0]), int(argv[1]), argv[2] == "1", int(argv[3])
    preload = [m for m in (argv[4] if len(argv) > 4 else "").split(",") if m]
    sock = socket.socket(fileno=fd)
    _set_pdeathsig()
    if os.getppid() != owner:
        os._exit(0)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the owner decides when we stop
    if nice:
        os.nice(nice)  # forking and every run it forks yield to the owner
    import importlib

    from .. import planners  # noqa: F401  (imported once, inherited by every run)

    seconds = 0.0
    if warm:  # before the plugins, which may be anything
        from ..warm import warm as warm_up

        # every built-in planner, however long compiling takes: a kernel left
        # cold compiles inside a run's deadline, and a run killed there never
        # writes it to the cache, so every later run would compile it again
        try:
            seconds = warm_up()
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
        _set_pdeathsig()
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
