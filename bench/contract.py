"""Contract run: schemathesis against a live ``tilt serve`` for a fixed time (issue 12, item 6).

Starts ``tilt serve`` on a free loopback port with a fresh database and a
tokens file (or uses ``--url`` and ``--token``), then runs ``st run`` with
every check but the authentication ones for ``--seconds`` (fuzzing and
stateful phases repeat until the time is spent), with an admin token so every
route is reachable. Writes the summary to ``bench/results/contract.md``.

    .venv/bin/python bench/contract.py                  # 120 s
    .venv/bin/python bench/contract.py --seconds 30 --out /tmp/contract.md

``positive_data_acceptance`` also accepts 422: the schema cannot state every
check the service makes (tiles on open cells, a planner that suits the board).
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import secrets
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[1]
ST = Path(sys.executable).with_name("st")
CONFIG = """\
[checks.positive_data_acceptance]
expected-statuses = ["2xx", "3xx", "401", "403", "404", "409", "422", "429"]
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_service(tmp: Path, token: str) -> tuple[subprocess.Popen, str]:
    (tmp / "tokens").write_text(f"contract admin {token}\n")
    port = free_port()
    # the viewer runs too, so its pages are in the document and fuzzed with the rest
    env = dict(os.environ, TILT_DB=str(tmp / "tilt.db"), TILT_VIEWER="1", TILT_VIEWER_PORT=str(free_port()),
               TILT_HOST="127.0.0.1", TILT_PORT=str(port),
               TILT_WORKERS="2", TILT_API_TOKENS=str(tmp / "tokens"), TILT_MAX_TIMEOUT="30",
               TILT_CREATE_RATE="0", TILT_MAX_ACTIVE_JOBS="0", PYTHONPATH=str(REPO))
    log = open(tmp / "serve.log", "wb")
    proc = subprocess.Popen([sys.executable, "-m", "tiltcore.cli", "serve"], env=env, cwd=REPO, stdout=log,
                            stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    end = time.monotonic() + 120
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise SystemExit(f"tilt serve exited: {(tmp / 'serve.log').read_text()[-2000:]}")
        try:
            if httpx.get(f"{url}/api/health", timeout=2).status_code == 200:
                return proc, url
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    proc.kill()
    raise SystemExit("tilt serve did not come up")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=int, default=120, help="time budget of the run (default 120)")
    ap.add_argument("--url", help="a running service instead of a fresh one")
    ap.add_argument("--token", help="an admin token of --url")
    ap.add_argument("--workers", default="1", help="schemathesis workers (default 1: its generator is not thread-safe on every Python)")
    ap.add_argument("--out", type=Path, default=REPO / "bench" / "results" / "contract.md")
    args = ap.parse_args()

    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        proc = None
        token = args.token or secrets.token_urlsafe(24)
        url = args.url
        if url is None:
            proc, url = start_service(tmp, token)
        (tmp / "schemathesis.toml").write_text(CONFIG)
        cmd = [str(ST), "--config-file", str(tmp / "schemathesis.toml"), "--no-color", "run", f"{url}/openapi.json",
               "--checks", "all", "--exclude-checks", "ignored_auth", "--max-time", str(args.seconds),
               "--workers", str(args.workers), "-H", f"Authorization: Bearer {token}"]
        started = time.time()
        load0 = os.getloadavg()[0]
        try:
            run = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
        finally:
            if proc is not None:
                proc.send_signal(signal.SIGTERM)
                try:
                    proc.wait(30)
                except subprocess.TimeoutExpired:
                    proc.kill()
        took = time.time() - started
        serve_log = (tmp / "serve.log").read_text() if proc is not None else ""
    output = run.stdout + run.stderr
    output = output.replace(token, "<token>")
    server_errors = serve_log.count("unexpected error on")
    lines = output.splitlines()
    at = next((i for i, line in enumerate(lines) if re.search(r"=+ SUMMARY =+", line)), max(0, len(lines) - 30))
    summary = [line for line in lines[at + 1:] if line.strip() and not line.startswith("Seed:")]
    shown = " ".join(cmd).replace(token, "<token>").replace(str(ST), "st")
    text = "\n".join([
        "# Contract run against a live service",
        "",
        f"`bench/contract.py`: schemathesis {_st_version()} for {args.seconds} s against `tilt serve` "
        f"({'a fresh one on loopback, with a tokens file and an admin token' if args.url is None else args.url}).",
        f"Machine: {platform.python_version()}, {platform.platform()}, {os.cpu_count()} cores shared with other "
        f"work (1-minute load average {load0:.1f} at the start).",
        "",
        f"Command (exit status {run.returncode}, {took:.0f} s):",
        "",
        f"    {shown}",
        "",
        f"- server errors in the service log (`unexpected error on`): **{server_errors}**",
        "- schemathesis summary:",
        "",
        *[f"      {line.rstrip()}" for line in summary[:40]],
        "",
        f"Recorded {time.strftime('%Y-%m-%d %H:%M:%S')}.",
        "",
    ])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    old = args.out.read_text() if args.out.exists() else ""
    if "\n## Notes" in old:  # kept from run to run
        text += old[old.index("\n## Notes"):]
    args.out.write_text(text)
    print(output[-6000:])
    print(f"\nwrote {args.out}")
    return 0 if run.returncode == 0 and server_errors == 0 else 1


def _st_version() -> str:
    try:
        import schemathesis

        return schemathesis.__version__
    except ImportError:  # pragma: no cover
        return "?"


if __name__ == "__main__":
    sys.exit(main())
