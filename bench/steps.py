"""Step-search benchmark: nodes per CPU second of incremental construction.

The planners that answer large targets (``mmp``, ``mmpt`` and their
options) spend their time in step searches, whose nodes cost more than
bfs's: every child is evaluated under the step's goal. This runs each
planner alone on a few instances without a seed for a fixed time and
records the step searches' stored nodes per CPU second in
bench/results/steps.json and steps.md. Node budgets end steps at the same
node at any speed, so the steps and nodes of a run are the same on every
machine until the time limit cuts it; only the rate depends on the machine.

    .venv/bin/python bench/steps.py [--seconds 10]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

from tiltcore import formats, planners
from record import save

HERE = Path(__file__).resolve().parent
#: (instance under bench/instances, planner, options): large boards without a
#: seed on which the planner searches for seconds, so the rate is the steps'
#: (p2's cave_13_120_5_5 and maze_15_80_3_5, measured before, are now
#: answered in 0.05-0.13 CPU s, where setting up the steps weighs most).
CASES = [
    ("p3/maze_20_160_10_3_notfixed_1.json", "mmpt", {"spares": True}),
    ("p3/cave_30_120_5_1_notfixed_1.json", "mmpt", {}),
    ("p3/maze_20_120_5_3_notfixed_1.json", "mmpt", {}),
    ("p3/cave_25_80_10_1_notfixed_1.json", "mmp", {"spares": True}),
]


def measure(path: Path, planner: str, options: dict, seconds: float) -> dict:
    """Steps, stored nodes and nodes per CPU second of one planner run (no shortening)."""
    inst = formats.load(path)
    opts = {**options, "shorten": False}
    planners.solve(inst, planner, timeout=0.5, options=opts)  # load the kernels first
    t0 = time.process_time()
    result = planners.solve(inst, planner, timeout=seconds, options=opts)
    cpu = time.process_time() - t0
    return {
        "instance": path.name, "planner": planner, "options": options, "status": str(result.status),
        "steps": result.extra.get("steps", 0), "nodes": result.nodes, "cpu_seconds": round(cpu, 2),
        "nodes_per_s": round(result.nodes / cpu) if cpu > 0 else None, "load_avg": round(os.getloadavg()[0], 2),
    }


def markdown(r: dict) -> str:
    lines = [
        "# Step searches (incremental construction)",
        "",
        f"Each planner alone for {r['seconds']} s, one process, Python {r['machine']['python']}, "
        f"{r['machine']['cpus']} cores; rates are stored nodes per CPU second of the process.",
        "",
        "| instance | planner | status | steps | nodes | CPU s | nodes/s | load |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for x in r["runs"]:
        name = x["planner"] + "".join(f":{k}" for k in sorted(x["options"]))
        lines.append(f"| {x['instance']} | {name} | {x['status']} | {x['steps']} | {x['nodes']:,} | "
                     f"{x['cpu_seconds']} | {x['nodes_per_s']:,} | {x['load_avg']} |")
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--out", default=str(HERE / "results" / "steps"))
    args = ap.parse_args()
    runs = []
    for name, planner, options in CASES:
        runs.append(measure(HERE / "instances" / name, planner, options, args.seconds))
        x = runs[-1]
        print(f"{x['instance']:34} {planner:5} {x['status']:8} {x['steps']:5} steps {x['nodes']:>9} nodes "
              f"{x['nodes_per_s']:>9} /s", flush=True)
    result = {"machine": {"python": platform.python_version(), "cpus": os.cpu_count()}, "seconds": args.seconds,
              "runs": runs}
    out = Path(args.out)
    save(out, result, markdown(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
