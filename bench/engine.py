"""Search engine benchmark: node rate, bytes per node, and bfs/gd/ggd on p1.

Prints its figures and records them in bench/results/engine.json and
engine.md. Not a test: the rates depend on the machine and its load; the
solves run at a node budget, so their plans and node counts do not (the
timeout only caps them).

    .venv/bin/python bench/engine.py [--nodes 2000000] [--timeout 60] [--rate-seconds 3] [--limit N]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

from tiltcore import formats, planners
from tiltcore.engine.arrays import compile_instance
from tiltcore.engine.search import Search
from tiltcore.planners.base import Limits
from record import save

HERE = Path(__file__).resolve().parent
P1 = HERE / "instances" / "p1"
#: The paper's code, measured on this kind of machine on p1-like instances (issue figures).
PAPER = {"bfs_nodes_per_s": [3500, 7000], "ggd_solved_share_10s": 0.45}


def instance_files(folder: Path, limit: int | None) -> list[Path]:
    files = sorted(p for p in folder.glob("*.json") if p.name != "manifest.json")
    return files[:limit] if limit else files


def rate(path: Path, mode: str, seconds: float) -> dict:
    """Stored nodes per second and bytes per stored node of one search."""
    inst = formats.load(path)
    search = Search(compile_instance(inst), mode)
    # CPU seconds of this process: a fair one-core figure even on a shared machine
    t0 = time.process_time()
    out = search.run(Limits(timeout=seconds, max_nodes=20_000_000))
    dt = time.process_time() - t0
    return {
        "instance": path.name, "mode": mode, "status": out.status, "nodes": out.nodes, "cpu_seconds": round(dt, 3),
        "nodes_per_s": round(out.nodes / dt) if dt > 0 else None,
        "bytes_per_node": round(search.bytes_per_node(), 1), "tiles": len(inst.tiles),
    }


def median(xs: list[float]) -> float | None:
    return round(statistics.median(xs), 3) if xs else None


def measure_rates(files: list[Path], seconds: float) -> list[dict]:
    rows = []
    for mode in ("bfs", "greedy"):
        for f in files:
            r = rate(f, mode, seconds)
            rows.append(r)
            print(f"rate {mode:6} {f.name:34} {r['nodes']:>9} nodes {r['nodes_per_s'] or 0:>9} /s "
                  f"{r['bytes_per_node']:6} B/node", flush=True)
    return rows


def rate_summary(rates: list[dict], mode: str) -> dict:
    rows = [r for r in rates if r["mode"] == mode and r["nodes"] >= 100_000]
    return {
        "runs_counted": len(rows),
        "median_nodes_per_s": median([r["nodes_per_s"] for r in rows]),
        "min_nodes_per_s": min((r["nodes_per_s"] for r in rows), default=None),
        "median_bytes_per_node": median([r["bytes_per_node"] for r in rows]),
        "max_bytes_per_node": max((r["bytes_per_node"] for r in rows), default=None),
    }


def measure_solves(files: list[Path], timeout: float, nodes: int) -> list[dict]:
    """bfs, gd and ggd on each instance within ``nodes`` stored nodes (``timeout`` only a cap).

    Below the cap the rows (status, nodes, plan) are the same on any machine.
    """
    rows = []
    for name in ("bfs", "gd", "ggd"):
        for f in files:
            r = planners.solve(formats.load(f), name, timeout=timeout, max_nodes=nodes)
            rows.append({"instance": f.name, "planner": name, "status": r.status, "length": r.length,
                         "seconds": round(r.seconds, 3), "nodes": r.nodes, "peak_mb": round(r.peak_mb, 1),
                         "verified": r.verified, "moves": r.moves, "load_avg": round(os.getloadavg()[0], 2)})
            print(f"solve {name:4} {f.name:34} {r.status:10} {r.length:5} moves {r.seconds:6.2f} s", flush=True)
    return rows


def solve_summary(runs: list[dict], name: str) -> dict:
    rows = [r for r in runs if r["planner"] == name]
    ok = [r for r in rows if r["status"] == "solved"]
    return {
        "instances": len(rows), "solved": len(ok), "solved_share": round(len(ok) / max(len(rows), 1), 3),
        "infeasible": sum(r["status"] == "infeasible" for r in rows),
        "median_seconds": median([r["seconds"] for r in ok]), "median_length": median([r["length"] for r in ok]),
        "capped": sum(r["status"] == "timeout" for r in rows),
        "all_verified": all(r["verified"] for r in ok),
        "median_load_avg": median([r.get("load_avg", 0) for r in rows]),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timeout", type=float, default=60.0, help="cap of each solve, seconds")
    ap.add_argument("--nodes", type=int, default=2_000_000, help="node budget of each solve")
    ap.add_argument("--rate-seconds", type=float, default=3.0)
    ap.add_argument("--limit", type=int, help="only the first N instances")
    ap.add_argument("--only", choices=["rate", "solve"], help="run one part; the other is kept from the last record")
    ap.add_argument("--out", default=str(HERE / "results" / "engine"))
    args = ap.parse_args()
    files = instance_files(P1, args.limit)
    out = Path(args.out)
    old = json.loads(out.with_suffix(".json").read_text()) if out.with_suffix(".json").exists() else {}
    planners.solve(formats.load(files[0]), "ggd", timeout=5)  # load the compiled kernels first

    rates = measure_rates(files, args.rate_seconds) if args.only != "solve" else old.get("rate_runs", [])
    runs = measure_solves(files, args.timeout, args.nodes) if args.only != "rate" else old.get("solve_runs", [])
    by = {(r["instance"], r["planner"]): r for r in runs}
    both = [n for (n, p), r in by.items() if p == "gd" and r["status"] == "solved"
            and by.get((n, "bfs"), {}).get("status") == "solved"]
    mismatch = [n for n in both if by[(n, "gd")]["length"] != by[(n, "bfs")]["length"]]
    result = {
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(), "load_avg": os.getloadavg()},
        "timeout_s": args.timeout if args.only != "rate" else old.get("timeout_s", args.timeout),
        "max_nodes": args.nodes if args.only != "rate" else old.get("max_nodes"),
        "rate_seconds": args.rate_seconds if args.only != "solve" else old.get("rate_seconds", args.rate_seconds),
        "instances": len(files),
        "rate": {"bfs": rate_summary(rates, "bfs"), "ggd": rate_summary(rates, "greedy")},
        "solve": {n: solve_summary(runs, n) for n in ("bfs", "gd", "ggd")},
        "gd_equals_bfs_length": {"both_solved": len(both), "mismatches": mismatch},
        "paper": PAPER, "rate_runs": rates, "solve_runs": runs,
    }
    save(out, result, markdown(result))
    return 0


def markdown(r: dict) -> str:
    rb, rg = r["rate"]["bfs"], r["rate"]["ggd"]
    lines = [
        "# Search engine benchmark (p1)",
        "",
        f"{r['instances']} instances of bench/instances/p1, one core, Python {r['machine']['python']}, "
        f"{r['machine']['cpus']} cores. Node rates are per CPU second of the search process, so they hold on a "
        "shared machine; solve times are wall-clock, and the median load average during the solve runs is given "
        "per planner.",
        "",
        "| measure | bfs | ggd | paper's code |",
        "|---|---|---|---|",
        f"| stored nodes/s (median) | {rb['median_nodes_per_s']} | {rg['median_nodes_per_s']} | 3,500-7,000 |",
        f"| stored nodes/s (lowest) | {rb['min_nodes_per_s']} | {rg['min_nodes_per_s']} | |",
        f"| bytes per stored node (median / max) | {rb['median_bytes_per_node']} / {rb['max_bytes_per_node']} | "
        f"{rg['median_bytes_per_node']} / {rg['max_bytes_per_node']} | |",
        "",
        f"Rates over runs of {r['rate_seconds']} s that stored at least 100,000 nodes "
        f"(bfs {rb['runs_counted']}, ggd {rg['runs_counted']} runs); bytes include the transposition table and "
        "spare capacity of the growable arrays.",
        "",
        f"| planner ({r.get('max_nodes') or 0:,} nodes each, {r['timeout_s']:g} s cap) | solved | infeasible | median s "
        "| median length | load avg |",
        "|---|---|---|---|---|---|",
    ]
    for n, s in r["solve"].items():
        lines.append(f"| {n} | {s['solved']}/{s['instances']} ({100 * s['solved_share']:.0f} %) | {s['infeasible']} | "
                     f"{s['median_seconds']} | {s['median_length']} | {s['median_load_avg']} |")
    g = r["gd_equals_bfs_length"]
    lines += ["", f"gd and bfs both solved {g['both_solved']} instances; plans of different length: "
              f"{len(g['mismatches'])}. The paper's ggd solves about 45 % of p1-like instances in 10 s here.", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
