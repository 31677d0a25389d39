"""The owner's handle on the launcher process, which forks one child per run.

Kept apart from :mod:`.process` (one run, owner side) because a launcher
outlives many runs and has its own message loop; what the launcher process
itself runs is in :mod:`.child`.
"""

from __future__ import annotations

import os
import pickle
import socket
import subprocess
import sys
import threading
import time
from multiprocessing.connection import Connection
from multiprocessing.connection import wait as wait_any
from typing import Iterable

from .protocol import RunnerError, _Exit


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
        #: ``(planners warmed, of how many)`` while the launcher warms up.
        self.warming: tuple[int, int] | None = None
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
        code = "import sys; from tiltcore.runs.child import launcher_main; launcher_main(sys.argv[1:])"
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
        elif kind == "warming":
            self.warming = (msg[1], msg[2])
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
    def kernels(self) -> str:
        """``ready`` once the launcher has loaded (or compiled) every planner's kernels, else how far it is."""
        if self.ready:
            return "ready"
        done, total = self.warming or (0, 0)
        return f"compiling: {done} of {total} planners ready" if total else "loading"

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
