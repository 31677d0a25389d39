"""Load benchmark of the service (issue 5, item 6).

Starts ``tilt serve`` on a free loopback port with a fresh database (or uses
``--url``), puts two long jobs on it, then lets ``--clients`` concurrent
clients work for ``--seconds``: each creates a board, submits a short job,
polls it every 100 ms until it ends, fetches its solution, and now and then
lists boards, fetches a board and asks for health. Afterwards every job a
client got a 202 for is checked: a job that is missing or never ends is
*lost*. Writes ``bench/results/load.json`` and ``load.md``.

    .venv/bin/python bench/load.py                 # 50 clients, 30 s
    .venv/bin/python bench/load.py --clients 10 --seconds 5 --out /tmp/load

Targets: p99 of fetching a job under 50 ms, no errors, no job lost.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import platform
import random
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import httpx

from tiltcore.result import JOB_ENDS
from record import save

REPO = Path(__file__).resolve().parents[1]
LONG = REPO / "bench" / "instances" / "p1" / "cave_6_40_3_2_fixed_1.json"
FINAL = {str(s) for s in JOB_ENDS}
POLL = 0.1


def small_board(rng: random.Random) -> dict:
    """A 6x4 open board with two tiles that bond a|b; random start cells, so every board differs."""
    cells = rng.sample([(x, y) for x in range(6) for y in range(4) if (x, y) not in ((0, 0), (1, 0))], 2)
    return {
        "format": "tilt", "version": 1, "name": "load",
        "board": {"width": 6, "height": 4, "rows": ["......"] * 4},
        "glue_rules": {"pairs": [["a", "b"]], "reflexive": False},
        "tiles": [{"x": cells[0][0], "y": cells[0][1], "glues": [None, "a", None, None]},
                  {"x": cells[1][0], "y": cells[1][1], "glues": [None, None, None, "b"]}],
        "target": [[0, 0], [1, 0]],
    }


class Conn:
    """A minimal HTTP/1.1 keep-alive client over asyncio streams.

    The load generator shares the machine with the service, so it should cost
    as little CPU as possible: a full HTTP library spends more per request
    than the service does. Bodies are JSON with a Content-Length.
    """

    def __init__(self, host: str, port: int):
        self.host, self.port = host, port
        self.reader: asyncio.StreamReader | None = None
        self.writer: asyncio.StreamWriter | None = None

    async def request(self, method: str, path: str, body: object = None) -> tuple[int, bytes]:
        if self.writer is None:
            self.reader, self.writer = await asyncio.open_connection(self.host, self.port)
        data = b"" if body is None else json.dumps(body).encode()
        head = f"{method} {path} HTTP/1.1\r\nHost: {self.host}\r\nContent-Length: {len(data)}\r\n"
        if body is not None:
            head += "Content-Type: application/json\r\n"
        self.writer.write(head.encode() + b"\r\n" + data)
        assert self.reader is not None
        status_line = await self.reader.readline()
        if not status_line:
            await self.close()
            raise ConnectionError("connection closed by the service")
        status = int(status_line.split()[1])
        length, close = 0, False
        while True:
            line = await self.reader.readline()
            if line in (b"\r\n", b""):
                break
            name, _, value = line.decode("latin-1").partition(":")
            name = name.strip().lower()
            if name == "content-length":
                length = int(value)
            elif name == "connection" and value.strip().lower() == "close":
                close = True
        payload = await self.reader.readexactly(length) if length else b""
        if close:
            await self.close()
        return status, payload

    async def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            try:
                await self.writer.wait_closed()
            except OSError:
                pass
        self.reader = self.writer = None


class Stats:
    """Latencies and failures per route."""

    def __init__(self) -> None:
        self.lat: dict[str, list[float]] = defaultdict(list)
        self.errors: dict[str, list[str]] = defaultdict(list)

    async def call(self, conn: Conn, route: str, method: str, path: str, ok: tuple[int, ...], body: object = None) -> dict | None:
        t0 = time.perf_counter()
        try:
            status, payload = await conn.request(method, path, body)
        except (OSError, ValueError, asyncio.IncompleteReadError) as e:
            self.errors[route].append(f"{type(e).__name__}: {e}")
            await conn.close()
            return None
        self.lat[route].append(time.perf_counter() - t0)
        if status not in ok:
            self.errors[route].append(f"{status}: {payload[:200]!r}")
            return None
        return json.loads(payload) if payload else {}


def pct(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    s = sorted(values)
    k = min(len(s) - 1, max(0, round(q / 100 * (len(s) - 1))))
    return s[k]


async def client_loop(n: int, url: str, stats: Stats, deadline: float, jobs: list[int]) -> None:
    rng = random.Random(n)
    host, port = url.split("//", 1)[1].rsplit(":", 1)
    c = Conn(host, int(port))
    i = 0
    while time.monotonic() < deadline:
        i += 1
        board = await stats.call(c, "POST /api/boards", "POST", "/api/boards", (201,), small_board(rng))
        if board is None:
            await asyncio.sleep(0.2)
            continue
        bid = board["id"]
        job = await stats.call(c, "POST /api/jobs", "POST", "/api/jobs", (202,),
                               {"board_id": bid, "planner": "bfs", "timeout_s": 10})
        if job is None:
            await asyncio.sleep(0.2)
            continue
        jid = job["id"]
        jobs.append(jid)
        status = job["status"]
        while status not in FINAL and time.monotonic() < deadline + 30:
            await asyncio.sleep(POLL)
            got = await stats.call(c, "GET /api/jobs/{id}", "GET", f"/api/jobs/{jid}", (200,))
            if got is not None:
                status = got["status"]
        if status == "solved":
            await stats.call(c, "GET /api/jobs/{id}/solution", "GET", f"/api/jobs/{jid}/solution", (200,))
        if i % 3 == 0:
            await stats.call(c, "GET /api/boards/{id}", "GET", f"/api/boards/{bid}", (200,))
        if i % 5 == 0:
            await stats.call(c, "GET /api/boards", "GET", "/api/boards?limit=20", (200,))
        if i % 10 == 0:
            await stats.call(c, "GET /api/health", "GET", "/api/health", (200,))
    await c.close()


def cpu_seconds(pid: int | None) -> float | None:
    """CPU seconds used so far by process ``pid`` (Linux), or None."""
    if pid is None:
        return None
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


async def run_load(url: str, clients: int, seconds: float, server_pid: int | None = None) -> dict:
    stats = Stats()
    jobs: list[int] = []
    long_ids: list[int] = []
    async with httpx.AsyncClient(base_url=url, timeout=30) as c:
        if LONG.exists():
            r = await c.post("/api/boards", content=LONG.read_bytes(), headers={"content-type": "application/json"})
            bid = r.json()["id"]
            for _ in range(2):
                r = await c.post("/api/jobs", json={"board_id": bid, "planner": "bfs", "timeout_s": seconds + 300})
                long_ids.append(r.json()["id"])
            for _ in range(200):  # until both run
                states = [(await c.get(f"/api/jobs/{j}")).json()["status"] for j in long_ids]
                if all(s == "running" for s in states):
                    break
                await asyncio.sleep(0.1)
        t0 = time.monotonic()
        cpu0 = time.process_time()
        server0 = cpu_seconds(server_pid)
        load0 = os.getloadavg()[0]
        deadline = t0 + seconds
        await asyncio.gather(*(client_loop(n, url, stats, deadline, jobs) for n in range(clients)))
        elapsed = time.monotonic() - t0
        client_cpu = time.process_time() - cpu0
        server1 = cpu_seconds(server_pid)
        load1 = os.getloadavg()[0]
        long_states = [(await c.get(f"/api/jobs/{j}")).json() for j in long_ids]
        long_ok = all(j["status"] == "running" and (j["progress"] or {}).get("nodes", 0) > 0 for j in long_states)
        for j in long_ids:
            await c.post(f"/api/jobs/{j}/cancel")
        # every accepted job must end, recorded
        end = time.monotonic() + 60
        final: dict[int, str] = {}
        pending = set(jobs)
        while pending and time.monotonic() < end:
            for j in list(pending):
                r = await c.get(f"/api/jobs/{j}")
                if r.status_code == 200 and r.json()["status"] in FINAL:
                    final[j] = r.json()["status"]
                    pending.discard(j)
            if pending:
                await asyncio.sleep(0.5)
        long_final = [(await c.get(f"/api/jobs/{j}")).json()["status"] for j in long_ids]
    routes = {}
    total = 0
    for route, lat in sorted(stats.lat.items()):
        total += len(lat)
        routes[route] = {
            "requests": len(lat), "rps": round(len(lat) / elapsed, 1),
            "p50_ms": round(1000 * pct(lat, 50), 2), "p99_ms": round(1000 * pct(lat, 99), 2),
            "max_ms": round(1000 * max(lat), 2), "mean_ms": round(1000 * statistics.fmean(lat), 2),
            "errors": len(stats.errors.get(route, [])),
        }
    errors = sum(len(v) for v in stats.errors.values())
    by_status: dict[str, int] = defaultdict(int)
    for s in final.values():
        by_status[s] += 1
    return {
        "clients": clients, "seconds": round(elapsed, 2), "requests": total, "rps": round(total / elapsed, 1),
        "errors": errors, "error_samples": {k: v[:3] for k, v in stats.errors.items()},
        "routes": routes,
        "jobs": {"submitted": len(jobs), "by_status": dict(by_status), "lost": len(pending), "lost_ids": sorted(pending)[:20]},
        "long_jobs": {"count": len(long_ids), "running_throughout": long_ok, "final": long_final},
        "client_cpu_share": round(client_cpu / elapsed, 3),
        "service_cpu_share": round((server1 - server0) / elapsed, 3) if server0 is not None and server1 is not None else None,
        "load_average": {"start": round(load0, 2), "end": round(load1, 2)},
    }


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(workers: int, db: Path, log: Path) -> tuple[subprocess.Popen, str]:
    port = free_port()
    env = dict(os.environ, TILT_DB=str(db), TILT_PORT=str(port), TILT_HOST="127.0.0.1", TILT_VIEWER="0",
               TILT_WORKERS=str(workers))
    proc = subprocess.Popen([sys.executable, "-m", "tiltcore.cli", "serve"], cwd=REPO, env=env,
                            stdout=open(log, "wb"), stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    for _ in range(1200):
        if proc.poll() is not None:
            raise SystemExit(f"the service exited:\n{log.read_text()[-2000:]}")
        try:
            if httpx.get(f"{url}/api/health", timeout=2).json()["executor"]["ready"]:
                return proc, url
        except (httpx.HTTPError, KeyError, ValueError):
            pass
        time.sleep(0.1)
    proc.kill()
    raise SystemExit("the service did not come up")


def markdown(res: dict) -> str:
    m = res["machine"]
    p99 = res["routes"].get("GET /api/jobs/{id}", {}).get("p99_ms", float("nan"))
    lines = [
        "# Load benchmark of the service",
        "",
        f"`bench/load.py`: {res['clients']} concurrent clients for {res['seconds']} s against `tilt serve` "
        f"({res['workers']} worker processes, SQLite), while two long `bfs` jobs run. Each client creates a "
        "board, submits a short `bfs` job, polls it every 100 ms until it ends, fetches the solution, and now and "
        "then lists boards, fetches a board and asks for health. Clients and service share the machine: "
        f"{m['cores']} cores, Python {m['python']}, {m['system']}; the load generator (a minimal asyncio "
        f"HTTP/1.1 client, one keep-alive connection per client) used {100 * res['client_cpu_share']:.0f} % of a core, "
        f"and the 1-minute load average went from {res['load_average']['start']} to {res['load_average']['end']} "
        "(other work on the machine included).",
        "",
        f"- requests: {res['requests']} ({res['rps']} per second), errors: **{res['errors']}**",
        f"- jobs submitted: {res['jobs']['submitted']}, ended: {dict(res['jobs']['by_status'])}, lost: **{res['jobs']['lost']}**",
        f"- long jobs running throughout: {res['long_jobs']['running_throughout']} (then cancelled: {res['long_jobs']['final']})",
        f"- p99 of `GET /api/jobs/{{id}}`: **{p99} ms**",
        f"- service process (API, store, dispatcher; not the job processes): "
        + (f"{100 * res['service_cpu_share']:.0f} % of a core" if res.get("service_cpu_share") is not None else "not measured"),
        "",
        "Targets: p99 of fetching a job under 50 ms: " + ("met" if p99 < 50 else "**not met**")
        + "; no errors: " + ("met" if res["errors"] == 0 else "**not met**")
        + "; no job lost: " + ("met" if res["jobs"]["lost"] == 0 else "**not met**") + ".",
        "",
        "| route | requests | per s | p50 ms | p99 ms | max ms | errors |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for route, r in res["routes"].items():
        lines.append(f"| `{route}` | {r['requests']} | {r['rps']} | {r['p50_ms']} | {r['p99_ms']} | {r['max_ms']} | {r['errors']} |")
    lines += ["", f"Recorded {res['recorded']}."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--url", help="benchmark a running service instead of starting one")
    ap.add_argument("--clients", type=int, default=50)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--workers", type=int, default=4, help="TILT_WORKERS of the started service (2 go to the long jobs)")
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "load"), help="writes OUT.json and OUT.md")
    args = ap.parse_args(argv)
    proc = None
    tmp = tempfile.TemporaryDirectory()
    try:
        url = args.url
        if url is None:
            proc, url = start_server(args.workers, Path(tmp.name) / "tilt.db", Path(tmp.name) / "serve.log")
        res = asyncio.run(run_load(url, args.clients, args.seconds, proc.pid if proc else None))
    finally:
        if proc is not None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
        tmp.cleanup()
    res["workers"] = args.workers if args.url is None else None
    res["machine"] = {"cores": os.cpu_count(), "python": platform.python_version(), "system": platform.platform()}
    res["recorded"] = time.strftime("%Y-%m-%d %H:%M:%S")
    out = Path(args.out)
    save(out, res, markdown(res))
    job_p99 = res["routes"].get("GET /api/jobs/{id}", {}).get("p99_ms", float("inf"))
    return 0 if res["errors"] == 0 and res["jobs"]["lost"] == 0 and job_p99 < 50 else 1


if __name__ == "__main__":
    sys.exit(main())
