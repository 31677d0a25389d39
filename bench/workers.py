"""auto with one and with more workers, alone and beside busy processes: the same plans, sooner.

Every run is a `tilt solve --planner auto --json` process, as a user runs
it; each solved plan is replayed by the simulator. Rows (status, moves'
digest, nodes, capped, wall seconds, the load) go to
bench/results/workers_<set>.jsonl, a summary to workers_<set>.md:
answered shares, whether every plan was the same in each configuration,
and the median wall time of more workers against one over the instances
one worker takes more than 3 s for.

    .venv/bin/python bench/workers.py --set p3 --timeout 60 [--workers 1 2] [--busy 2] [--limit N]

With ``--nodes N`` every solve gets a node budget of N and the timeout is
only its cap: the same work on a machine too slow for the time limit (a
limit of T seconds shares out T x 400,000 nodes). ``--only`` picks
instances by name, ``--out`` writes the rows and summary elsewhere.
``--planner mmp|mmpt|dfp`` times an incremental planner instead, whose
helpers search the steps a build may try next.

The configurations of one instance run next to each other, so a machine
whose speed drifts over the minutes of a sweep (a shared host) slows both
alike. ``--repeat K`` runs each instance's configurations K times, in
turn forwards and backwards; a configuration's wall time is then the
median of its runs, and the ratio of two the median of their ratios run by
run.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from tiltcore import formats
from tiltcore.sim import verify

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "bench" / "results"


def solve(path: Path, timeout: float, workers: int, nodes: int | None = None, planner: str = "auto") -> dict:
    tilt = Path(sys.executable).parent / "tilt"
    t0 = time.perf_counter()
    budget = ["--nodes", str(nodes)] if nodes else []
    proc = subprocess.run([str(tilt), "solve", str(path), "--planner", planner, "--timeout", str(timeout), "--json",
                           "--quiet", "--workers", str(workers), *budget], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    try:
        r = json.loads(proc.stdout)
    except json.JSONDecodeError:
        r = {"status": "error", "reason": (proc.stderr or proc.stdout).strip()[-300:]}
    moves = r.get("moves") or ""
    return {
        "instance": path.stem, "planner": planner, "workers": workers, "status": r.get("status"),
        "length": r.get("length"),
        "moves_sha": hashlib.sha256(moves.encode()).hexdigest()[:16] if moves else None,
        "replayed": bool(moves) and verify(formats.load(path), moves), "nodes": r.get("nodes"),
        "capped": r.get("capped"), "seconds": r.get("seconds"), "wall_s": round(wall, 2),
        "used": r.get("used"), "load": round(os.getloadavg()[0], 2), "refined_ahead": bool(r.get("refined_ahead")),
    }


def solve_beside(path: Path, timeout: float, workers: int, load: int, nodes: int | None, planner: str) -> dict:
    """:func:`solve` with ``load`` busy processes running beside it."""
    hogs = busy(load)
    try:
        return solve(path, timeout, workers, nodes, planner)
    finally:
        for h in hogs:
            h.kill()


def busy(count: int) -> list[subprocess.Popen]:
    """``count`` processes that keep a core each busy."""
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(count)]


def median_row(runs: list[dict]) -> dict:
    """One configuration's runs of one instance as one row: the last run's, with the median wall time,
    capped if any run was, and no plan digest unless every run gave the same plan."""
    row = dict(runs[-1])
    row["wall_s"] = statistics.median(r["wall_s"] for r in runs)
    row["capped"] = any(r["capped"] for r in runs)
    if len({r["moves_sha"] for r in runs}) > 1:
        row["moves_sha"] = None
    row["runs"] = [r["wall_s"] for r in runs]
    return row


def paired_ratio(runs: list[dict], base: list[dict]) -> float:
    """The median over the repeats of ``runs``' wall time against ``base``'s run of the same repeat."""
    return statistics.median(r["wall_s"] / b["wall_s"] for r, b in zip(runs, base))


def summary(rows: list[dict], timeout: float, nodes: int | None = None, planner: str = "auto") -> str:
    configs = sorted({(r["workers"], r["busy"]) for r in rows})
    runs: dict[tuple, list[dict]] = {}
    for r in rows:
        runs.setdefault((r["instance"], r["workers"], r["busy"]), []).append(r)
    by = {k: median_row(v) for k, v in runs.items()}
    names = sorted({r["instance"] for r in rows})
    at = f"{nodes:,} nodes (at most {timeout:g} s)" if nodes else f"{timeout:g} s"
    lines = [f"# {planner} with workers, {len(names)} instances at {at}", "",
             "| workers | busy processes | answered | capped | median wall s (answered) |", "|---|---|---|---|---|"]
    for w, b in configs:
        got = [by[(n, w, b)] for n in names if (n, w, b) in by]
        ok = [r for r in got if r["status"] == "solved" and r["replayed"]]
        med = round(statistics.median(r["wall_s"] for r in ok), 2) if ok else None
        lines.append(f"| {w} | {b} | {len(ok)}/{len(got)} | {sum(bool(r['capped']) for r in got)} | {med} |")
    base = configs[0]
    lines += ["", f"Against {base[0]} worker(s) with {base[1]} busy processes:", ""]
    for w, b in configs[1:]:
        both = [n for n in names if (n, *base) in by and (n, w, b) in by]
        same = [n for n in both if by[(n, *base)]["moves_sha"] == by[(n, w, b)]["moves_sha"]]
        uncapped = [n for n in both if not by[(n, *base)]["capped"] and not by[(n, w, b)]["capped"]]
        same_uncapped = [n for n in uncapped if n in same]
        slow = [n for n in both if by[(n, *base)]["status"] == "solved" and by[(n, *base)]["wall_s"] > 3
                and by[(n, w, b)]["status"] == "solved"]
        ratios = {n: paired_ratio(runs[(n, w, b)], runs[(n, *base)]) for n in slow}
        ratio = statistics.median(ratios.values()) if slow else None
        lines.append(f"- {w} worker(s), {b} busy: the same plan on {len(same)} of {len(both)} instances "
                     f"({len(same_uncapped)} of the {len(uncapped)} neither run was capped on); median wall time "
                     f"{'-' if ratio is None else f'{ratio:.2f}'}x over the {len(slow)} that one worker takes over 3 s")
        lines += [f"  - {n}: {ratios[n]:.2f}x (runs {by[(n, *base)]['runs']} s and {by[(n, w, b)]['runs']} s)"
                  for n in slow]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", default="p3")
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--busy", type=int, default=0, help="also run one worker beside this many busy processes")
    ap.add_argument("--limit", type=int)
    ap.add_argument("--nodes", type=int, help="node budget of each solve; the timeout is then only its cap")
    ap.add_argument("--only", nargs="+", help="instances by name (without .json)")
    ap.add_argument("--out", type=Path, help="rows to this .jsonl (summary beside it) instead of bench/results")
    ap.add_argument("--planner", default="auto", help="the planner (auto; mmp, mmpt and dfp take workers too)")
    ap.add_argument("--repeat", type=int, default=1, help="runs of each configuration, in turn forwards and backwards")
    args = ap.parse_args()
    files = sorted(p for p in (ROOT / "bench" / "instances" / args.set).glob("*.json") if p.name != "manifest.json")
    files = [p for p in files if not args.only or p.stem in args.only]
    files = files[: args.limit] if args.limit else files
    out = args.out or RESULTS / f"workers_{args.set}.jsonl"
    rows = []
    configs = [(w, 0) for w in args.workers] + ([(1, args.busy)] if args.busy else [])
    with out.open("w") as f:
        for path in files:
            for rep in range(args.repeat):
                for workers, load in configs if rep % 2 == 0 else configs[::-1]:
                    row = {**solve_beside(path, args.timeout, workers, load, args.nodes, args.planner), "busy": load,
                           "timeout": args.timeout, "max_nodes": args.nodes, "repeat": rep}
                    rows.append(row)
                    f.write(json.dumps(row) + "\n")
                    f.flush()
                    print(f"{path.stem:34} w{workers} b{load} {row['status']:9} {row['length'] or 0:6} "
                          f"{row['nodes'] or 0:>10} nodes {row['wall_s']:6.1f} s capped={row['capped']}", flush=True)
    text = summary(rows, args.timeout, args.nodes, args.planner)
    out.with_suffix(".md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
