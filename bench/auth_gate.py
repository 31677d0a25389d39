"""What the access check costs per request: the AuthGate middleware around an app that does nothing.

The load benchmark (bench/load.py) cannot show a few microseconds on a
shared machine, so this times the gate alone, in process, CPU time: without
tokens (the loopback default), with a tokens file of 3 and of 100 tokens (a
known token, and an unknown one that is compared with every token). Writes
``bench/results/auth_gate.md``.

    .venv/bin/python bench/auth_gate.py
"""

from __future__ import annotations

import argparse
import asyncio
import os
import platform
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from app.auth import AuthGate, Token, Tokens  # noqa: E402


async def _nothing(scope: dict, receive: object, send: object) -> None:
    return None


async def _refused(message: dict) -> None:
    return None


def per_request_us(gate: AuthGate, headers: list[tuple[bytes, bytes]], n: int) -> float:
    """CPU microseconds per request through ``gate`` (median of five rounds)."""
    scope_base = {"type": "http", "path": "/api/jobs/1", "method": "GET", "client": ("127.0.0.1", 5000),
                  "query_string": b"", "headers": headers}

    async def run() -> None:
        for _ in range(n):
            await gate(dict(scope_base), None, _refused)

    rounds = []
    for _ in range(5):
        t = time.process_time()
        asyncio.run(run())
        rounds.append((time.process_time() - t) / n * 1e6)
    return sorted(rounds)[2]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-n", type=int, default=50_000, help="requests per round (default 50,000)")
    ap.add_argument("--out", type=Path, default=REPO / "bench" / "results" / "auth_gate.md")
    args = ap.parse_args()
    few = Tokens([Token(f"user{i}", "write", f"secret-token-{i:04d}-abcdefgh") for i in range(3)])
    many = Tokens([Token(f"user{i}", "write", f"secret-token-{i:04d}-abcdefgh") for i in range(100)])
    known = [(b"authorization", b"Bearer secret-token-0001-abcdefgh")]
    unknown = [(b"authorization", b"Bearer not-a-token-of-this-service")]
    baseline = per_request_us(AuthGate(_nothing, None), [], args.n)  # type: ignore[arg-type]
    rows = [
        ("no tokens (loopback default)", baseline),
        ("3 tokens, a known one", per_request_us(AuthGate(_nothing, few), known, args.n)),  # type: ignore[arg-type]
        ("3 tokens, an unknown one (401)", per_request_us(AuthGate(_nothing, few), unknown, args.n)),  # type: ignore[arg-type]
        ("100 tokens, a known one", per_request_us(AuthGate(_nothing, many), known, args.n)),  # type: ignore[arg-type]
    ]
    lines = [
        "# Cost of the access check",
        "",
        f"`bench/auth_gate.py`: the AuthGate middleware around an app that does nothing, {args.n:,} requests a "
        "round, CPU time, median of five rounds (the event loop's own cost per call included).",
        f"Machine: Python {platform.python_version()}, {platform.platform()}, {os.cpu_count()} cores shared with "
        f"other work (1-minute load average {os.getloadavg()[0]:.1f}).",
        "",
        "| case | µs per request |",
        "| --- | ---: |",
        *[f"| {name} | {us:.1f} |" for name, us in rows],
        "",
        "For scale: the service spends about 750 µs of CPU on one `GET /api/jobs/{id}` (bench/results/load.md).",
        "",
        f"Recorded {time.strftime('%Y-%m-%d %H:%M:%S')}.",
        "",
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
