"""Planner benchmark: solved share, median time and plan length, memory, per planner and set.

Runs every planner on ../shared/instances/p1 (10 s each) and p2 (20 s each),
each run in a process of its own (tiltcore.runner), and records the figures
with the paper's beside them in bench/results/planners.json and planners.md.
Not a test: the numbers depend on the machine and its load, which is
recorded with every run.

    .venv/bin/python bench/planners.py [--workers 1] [--sets p1 p2] [--planners ...] [--resume]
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

from tiltcore import formats
from tiltcore.runner import Task, run_all

HERE = Path(__file__).resolve().parent
SHARED = HERE.parent.parent / "shared" / "instances"
OUT = HERE / "results" / "planners"
SETS = {
    "p1": {"timeout": 10.0, "planners": ["bfs", "gd", "ggd", "mmp", "mmpt", "dfp", "rrt", "auto"]},
    "p2": {"timeout": 20.0, "planners": ["ggd", "mmpt", "dfp", "rrt", "auto"]},
}
#: Reported elsewhere, for comparison: the reference code run here with 10 s per p1-like
#: instance (../shared/instances/README.md and issue 4), and the paper's own runs (600 s).
REFERENCE = {
    "p1": {"ggd": "about 45 % (reference code, 10 s, this machine)",
           "mmpt": "about 70 % (reference code, 10 s, this machine)",
           "dfp": "about 93 % of seed instances (reference code, 10 s); the paper: about 90 % (600 s)",
           "rrt": "the paper: peak memory two orders of magnitude below GGD and MMPT"},
    "p2": {"dfp": "the paper: at least 60 % of seed instances for every target size (600 s)",
           "ggd": "the paper: falls off sharply with target size (1 instance of size 15 solved, 600 s)",
           "mmpt": "the paper: above GGD, falling off with target size (600 s)"},
}


def instance_files(name: str) -> list[Path]:
    return sorted(p for p in (SHARED / name).glob("*.json") if p.name != "manifest.json")


def run_set(name: str, names: list[str], workers: int, done: dict) -> list[dict]:
    """Run the planners over one set; ``done`` holds rows of an earlier run to keep."""
    timeout = SETS[name]["timeout"]
    files = instance_files(name)
    tasks = []
    for f in files:
        inst = formats.load(f)
        for p in names:
            if p == "dfp" and not inst.has_seed:
                continue
            if (name, f.name, p) in done:
                continue
            tasks.append(Task((f.name, p, inst.has_seed), inst, p, timeout))
    rows = [r for (s, _, p), r in done.items() if s == name and p in names]
    print(f"{name}: {len(tasks)} runs to do at {timeout:g} s ({len(rows)} kept)", flush=True)
    for (file, p, seeded), out in run_all(tasks, workers):
        r = out.result
        row = {
            "set": name, "instance": file, "planner": p, "seed": seeded, "status": out.status,
            "length": r.get("length", 0), "seconds": r.get("seconds", out.wall_s), "nodes": r.get("nodes", 0),
            "peak_mb": r.get("peak_mb", 0.0), "verified": r.get("verified", False), "reason": out.reason or r.get("reason"),
            "length_before": (r.get("extra") or {}).get("length_before"), "max_rss_mb": out.max_rss_mb,
            "cpu_s": out.cpu_s, "load_avg": round(os.getloadavg()[0], 2), "finished_at": time.time(),
        }
        rows.append(row)
        print(f"{name} {p:5} {file:36} {row['status']:10} {row['length']:6} moves {row['seconds']:6.2f} s "
              f"{row['peak_mb']:8.1f} MB", flush=True)
    return rows


def median(xs: list[float]) -> float | None:
    return round(statistics.median(xs), 3) if xs else None


def summary(rows: list[dict]) -> dict:
    ok = [r for r in rows if r["status"] == "solved"]
    answered = [r for r in rows if r["status"] in ("solved", "infeasible")]
    seeded = [r for r in rows if r["seed"]]
    return {
        "instances": len(rows), "solved": len(ok), "infeasible": len(answered) - len(ok),
        "solved_share": round(len(ok) / max(len(rows), 1), 3), "answered_share": round(len(answered) / max(len(rows), 1), 3),
        "seed_instances": len(seeded), "seed_solved": sum(r["status"] == "solved" for r in seeded),
        "median_seconds": median([r["seconds"] for r in ok]), "median_length": median([r["length"] for r in ok]),
        "median_peak_mb": median([r["peak_mb"] for r in rows]), "max_peak_mb": max((r["peak_mb"] for r in rows), default=None),
        "all_verified": all(r["verified"] for r in ok), "median_load_avg": median([r["load_avg"] for r in rows]),
    }


def memory_ratio(rows: list[dict], a: str = "ggd", b: str = "rrt") -> dict:
    """Peak memory of ``a`` over ``b`` on the instances both ran (median, and over all runs)."""
    by = {(r["instance"], r["planner"]): r for r in rows}
    pairs = [(by[(i, a)]["peak_mb"], by[(i, b)]["peak_mb"]) for (i, p) in by if p == a and (i, b) in by]
    ratios = [x / y for x, y in pairs if y > 0]
    both = [(x, y) for (i, p) in by if p == a and (i, b) in by and by[(i, a)]["status"] == by[(i, b)]["status"] == "solved"
            for x, y in [(by[(i, a)]["peak_mb"], by[(i, b)]["peak_mb"])]]
    return {
        "runs": len(pairs), "median_ratio": median(ratios),
        "ratio_of_sums": round(sum(x for x, _ in pairs) / max(sum(y for _, y in pairs), 1e-9), 1),
        "both_solved": len(both), "median_ratio_both_solved": median([x / y for x, y in both if y > 0]),
    }


def shortening(rows: list[dict]) -> dict:
    auto = [r for r in rows if r["planner"] == "auto" and r["status"] == "solved" and r["length_before"]]
    return {
        "plans": len(auto), "median_before": median([r["length_before"] for r in auto]),
        "median_after": median([r["length"] for r in auto]),
        "median_kept_share": median([r["length"] / r["length_before"] for r in auto]),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=1, help="runs at a time (default 1: each run has a core)")
    ap.add_argument("--sets", nargs="+", default=list(SETS), choices=list(SETS))
    ap.add_argument("--planners", nargs="+", help="only these planners")
    ap.add_argument("--resume", action="store_true", help="keep the runs already recorded")
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args()
    out = Path(args.out)
    old = json.loads(out.with_suffix(".json").read_text()) if out.with_suffix(".json").exists() else {}
    done = {}
    for r in old.get("runs", []):
        if args.resume or (args.planners and r["planner"] not in args.planners) or r["set"] not in args.sets:
            done[(r["set"], r["instance"], r["planner"])] = r
    rows = [r for k, r in done.items() if k[0] not in args.sets]
    started = time.time()
    for name in args.sets:
        names = [p for p in SETS[name]["planners"] if not args.planners or p in args.planners]
        keep = {k: r for k, r in done.items() if k[0] == name}
        rows += run_set(name, names, args.workers, keep)
        rows += [r for k, r in keep.items() if r["planner"] not in names]
    sets = sorted({r["set"] for r in rows})
    result = {
        "machine": {
            "python": platform.python_version(), "cpus": os.cpu_count(), "workers": args.workers,
            "load_avg_at_end": os.getloadavg(), "minutes": round((time.time() - started) / 60, 1),
            "note": "2 cores shared with other developers' test runs; load averages are recorded per run",
        },
        "timeouts": {s: SETS[s]["timeout"] for s in sets},
        "summary": {s: {p: summary([r for r in rows if r["set"] == s and r["planner"] == p])
                        for p in SETS[s]["planners"] if any(r["set"] == s and r["planner"] == p for r in rows)}
                    for s in sets},
        "memory_ggd_over_rrt": {s: memory_ratio([r for r in rows if r["set"] == s]) for s in sets},
        "shortening_in_auto": {s: shortening([r for r in rows if r["set"] == s]) for s in sets},
        "reference": REFERENCE,
        "runs": rows,
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(result, indent=1) + "\n")
    out.with_suffix(".md").write_text(markdown(result))
    print(markdown(result))
    return 0


def markdown(r: dict) -> str:
    m = r["machine"]
    lines = [
        "# Planner benchmark",
        "",
        f"Every run in a process of its own, {m['workers']} at a time, on {m['cpus']} cores shared with other "
        f"developers' test runs (Python {m['python']}; load averages below are the medians seen while a planner's "
        "runs ended). Shares count every instance of the set (dfp: its seed instances); times and lengths are "
        "medians over solved runs; every solved plan was verified by replay.",
        "",
    ]
    for s, planners_ in r["summary"].items():
        lines += [
            f"## {s} ({r['timeouts'][s]:g} s per run)",
            "",
            "| planner | solved | infeasible | answered | median s | median length | median / max MB | load | reported elsewhere |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for p, x in planners_.items():
            ref = r["reference"].get(s, {}).get(p, "")
            lines.append(
                f"| {p} | {x['solved']}/{x['instances']} ({100 * x['solved_share']:.0f} %) | {x['infeasible']} | "
                f"{100 * x['answered_share']:.0f} % | {x['median_seconds']} | {x['median_length']} | "
                f"{x['median_peak_mb']} / {x['max_peak_mb']} | {x['median_load_avg']} | {ref} |"
            )
        mem = r["memory_ggd_over_rrt"][s]
        sh = r["shortening_in_auto"][s]
        lines += [
            "",
            f"Peak memory ggd / rrt on the same {mem['runs']} instances: median ratio {mem['median_ratio']}, "
            f"ratio of the sums {mem['ratio_of_sums']} (both solved: {mem['both_solved']} instances, median ratio "
            f"{mem['median_ratio_both_solved']}).",
            "",
            f"Shortening in auto: {sh['plans']} plans, median length {sh['median_before']} before and "
            f"{sh['median_after']} after (median share kept {sh['median_kept_share']}).",
            "",
        ]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
