"""Planners on the large p3 instances, one `tilt solve` process at a time.

Each run is its own process (as a user would run it), so compilation is
cached and not counted; the script records wall seconds from the result,
the CPU seconds of the process and the 1-minute load average when it
ended, because the machine is shared. Rows go to
bench/results/p3_large.jsonl (appended), a table to stdout.

    .venv/bin/python bench/planners_large.py --planner auto dfp --timeout 60 [--only fixed]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
INSTANCES = ROOT / "bench" / "instances" / "p3"
OUT = ROOT / "bench" / "results" / "p3_large.jsonl"


def run(path: Path, planner: str, timeout: float) -> dict:
    """One `tilt solve --json` run: its result fields plus cpu seconds and load."""
    tilt = Path(sys.executable).parent / "tilt"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(
        [str(tilt), "solve", str(path), "--planner", planner, "--timeout", str(timeout), "--json"],
        capture_output=True, text=True,
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    try:
        result = json.loads(proc.stdout)
    except json.JSONDecodeError:
        result = {"status": "error", "reason": (proc.stderr or proc.stdout).strip()[-200:]}
    return {
        "instance": path.stem, "planner": planner, "timeout": timeout, "status": result.get("status"),
        "seconds": result.get("seconds"), "length": result.get("length"), "process_cpu_s": round(cpu, 2),
        "process_wall_s": round(wall, 2), "load": round(os.getloadavg()[0], 2), "used": result.get("used"),
        "reason": result.get("reason"), "finished_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--planner", nargs="+", default=["auto"])
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--only", choices=["fixed", "notfixed"], help="seed instances only, or those without a seed")
    args = ap.parse_args()
    files = sorted(p for p in INSTANCES.glob("*.json") if p.name != "manifest.json")
    if args.only == "fixed":
        files = [p for p in files if p.stem.endswith("_fixed_1")]
    elif args.only == "notfixed":
        files = [p for p in files if "_notfixed_" in p.stem]
    print("| instance | planner | status | seconds | steps | process CPU s | load |")
    print("|---|---|---|---|---|---|---|")
    with OUT.open("a") as out:
        for path in files:
            for planner in args.planner:
                if planner == "dfp" and "_notfixed_" in path.stem:
                    continue
                row = run(path, planner, args.timeout)
                out.write(json.dumps(row) + "\n")
                out.flush()
                secs = row["seconds"]
                print(f"| {row['instance']} | {planner} | {row['status']} | "
                      f"{secs:.2f} | {row['length'] or ''} | {row['process_cpu_s']} | {row['load']} |" if secs is not None
                      else f"| {row['instance']} | {planner} | {row['status']} | | | {row['process_cpu_s']} | {row['load']} |",
                      flush=True)


if __name__ == "__main__":
    main()
