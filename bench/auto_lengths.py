"""auto's plan lengths and answer times on an instance set, against the proved optima.

Runs ``tilt solve --planner auto --timeout T --json`` once per instance of
bench/instances/SET, one process at a time, and appends a row per run to
bench/results/auto_SET.jsonl under a label (say, the commit); ``--table``
prints each label's figures as Markdown (for bench/results/auto_SET.md).
The ratio is auto's length over the optimum, on the instances whose
optimum gd or bfs proved (bench/results/SET_optima.json, by
bench/p1_optima.py). ``--tree`` runs the tiltcore of another source tree,
say a copy of an older commit, for figures from before a change.

    .venv/bin/python bench/auto_lengths.py --label after [--options '{"improve": true}'] [--timeout 10]
    .venv/bin/python bench/auto_lengths.py --set p2 --timeout 20 --label after --only NAME...
    .venv/bin/python bench/auto_lengths.py --table
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "bench" / "results"


#: Runs the tilt command of the tree in argv[1] (ahead of the installed one) on argv[2:].
FROM_TREE = (
    "import sys; tree = sys.argv.pop(1); sys.path.insert(0, tree);"
    " sys.meta_path[:] = [f for f in sys.meta_path if not type(f).__module__.startswith('__editable__')];"
    " from tiltcore.cli import main; sys.exit(main(sys.argv[1:]))"
)


def run(path: Path, timeout: float, options: str | None, tree: str | None) -> dict:
    """One ``tilt solve --planner auto`` process (of another source tree if given): the fields that matter here."""
    cmd = [sys.executable, "-c", FROM_TREE, tree] if tree else [sys.executable, "-m", "tiltcore.cli"]
    cmd += ["solve", str(path), "--planner", "auto", "--timeout", str(timeout), "--json", "--quiet"]
    if options:
        cmd += ["--options", options]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    try:
        r = json.loads(proc.stdout)
    except json.JSONDecodeError:
        r = {"status": "error", "reason": (proc.stderr or proc.stdout).strip()[-200:]}
    return {"status": r.get("status"), "length": r.get("length"), "seconds": r.get("seconds"),
            "lower_bound": r.get("lower_bound"), "used": r.get("used"), "length_before": r.get("length_before"),
            "shorten_seconds": r.get("shorten_seconds"), "process_wall_s": round(wall, 2),
            "load": round(os.getloadavg()[0], 2)}


def ratios(rows: list[dict], optima: dict) -> list[tuple[str, float]]:
    """``(instance, length / optimum)`` of the solved rows whose optimum is proved."""
    out = []
    for r in rows:
        opt = (optima.get(r["instance"]) or {}).get("optimum")
        if opt and r["status"] == "solved":
            out.append((r["instance"], r["length"] / opt))
    return out


def table(rows: list[dict], optima: dict) -> str:
    """Markdown: per label, the ratios' worst, median and count, auto's seconds; then per instance."""
    labels = list(dict.fromkeys(r["label"] for r in rows))
    by = {lab: {r["instance"]: r for r in rows if r["label"] == lab} for lab in labels}
    lines = ["| label | timeout | proved optima | auto solved of them | worst ratio | median ratio | within 1.15 |"
             " median s | max s | median load |", "|---|---|---|---|---|---|---|---|---|---|"]
    proved = [n for n, o in optima.items() if o.get("optimum")]
    for lab in labels:
        rs = list(by[lab].values())
        rat = [x for _, x in ratios(rs, optima)]
        secs = [r["seconds"] for r in rs if r.get("seconds") is not None]
        worst = max(rat) if rat else float("nan")
        lines.append(
            f"| {lab} | {rs[0]['timeout']:g} | {len(proved)} | {len(rat)} | {worst:.3f} | "
            f"{statistics.median(rat) if rat else float('nan'):.3f} | {sum(x <= 1.15 for x in rat)} | "
            f"{statistics.median(secs):.2f} | {max(secs):.2f} | {statistics.median(r['load'] for r in rs):.2f} |"
        )
    lines += ["", "| instance | optimum | " + " | ".join(labels) + " |", "|---|---|" + "---|" * len(labels)]
    for name in sorted({r["instance"] for r in rows}):
        opt = (optima.get(name) or {}).get("optimum")
        cells = []
        for lab in labels:
            r = by[lab].get(name)
            if r is None:
                cells.append("")
            elif r["status"] != "solved":
                cells.append(r["status"])
            else:
                lb = r.get("lower_bound")
                cells.append(f"{r['length']}" + (f" ({r['length'] / opt:.2f})" if opt else "")
                             + (f" lb {lb}" if lb is not None else "") + f", {r['seconds']:.1f} s")
        lines.append(f"| {name} | {opt if opt else '-'} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", default="p1", help="instance set under bench/instances (default p1)")
    ap.add_argument("--label", help="name of this run's rows (say, the commit)")
    ap.add_argument("--timeout", type=float, default=10.0)
    ap.add_argument("--options", help="auto's options as a JSON object")
    ap.add_argument("--only", nargs="+", help="instance names (default: all of p1)")
    ap.add_argument("--tree", help="run the tiltcore of this source tree (say, a copy of an older commit)")
    ap.add_argument("--table", action="store_true", help="print the Markdown table of the rows and stop")
    args = ap.parse_args(argv)
    optima_file, out = RESULTS / f"{args.set}_optima.json", RESULTS / f"auto_{args.set}.jsonl"
    optima = json.loads(optima_file.read_text()) if optima_file.exists() else {}
    rows = [json.loads(x) for x in out.read_text().splitlines()] if out.exists() else []
    if args.table:
        print(table(rows, optima), end="")
        return 0
    if not args.label:
        ap.error("--label is required to run")
    done = {r["instance"] for r in rows if r["label"] == args.label}
    paths = sorted(p for p in (ROOT / "bench" / "instances" / args.set).glob("*.json") if p.name != "manifest.json")
    for path in paths:
        if path.stem in done or (args.only and path.stem not in args.only):
            continue
        row = {"label": args.label, "instance": path.stem, "timeout": args.timeout, "options": args.options,
               **run(path, args.timeout, args.options, args.tree)}
        with out.open("a") as f:
            f.write(json.dumps(row) + "\n")
        opt = (optima.get(path.stem) or {}).get("optimum")
        print(f"{path.stem}: {row['status']} {row['length']} (optimum {opt}) in {row['seconds']} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
