"""Shortest plan lengths of the p1 instances, proved by the exact planners.

An optimum comes from a ``gd`` (A* on the consistent h_GD) or ``bfs`` run
that solved: the sweep's rows at 10 s (bench/results/sweep/p1.jsonl) where
there is one, replayed on the instance here, else one ``tilt solve --planner
gd --timeout 60`` process. Instances neither proves keep the lower bound
the run reached. Writes bench/results/p1_optima.json (resumable: instances
already there are kept).

    .venv/bin/python bench/p1_optima.py [--timeout 60] [--max-mb 6000]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

from tiltcore import formats
from tiltcore.sim import verify

ROOT = Path(__file__).resolve().parent.parent
INSTANCES = ROOT / "bench" / "instances" / "p1"
SWEEP = ROOT / "bench" / "results" / "sweep" / "p1.jsonl"
OUT = ROOT / "bench" / "results" / "p1_optima.json"
EXACT = ("gd", "bfs")


def instances() -> list[Path]:
    """The set's instance files (not its manifest)."""
    return sorted(p for p in INSTANCES.glob("*.json") if p.name != "manifest.json")


def from_sweep(path: Path) -> dict | None:
    """The shortest exact-planner plan of the sweep for this instance, if one replays here."""
    if not SWEEP.exists():
        return None
    inst = formats.load(path)
    best = None
    for line in SWEEP.read_text().splitlines():
        row = json.loads(line)
        if row.get("name") != path.stem or row.get("planner") not in EXACT:
            continue
        if row["status"] == "infeasible":
            return {"status": "infeasible", "optimum": None, "planner": row["planner"], "source": "sweep",
                    "timeout": row.get("timeout"), "seconds": row.get("seconds")}
        if row["status"] == "solved" and verify(inst, row["moves"]):
            if best is None or len(row["moves"]) < best["optimum"]:
                best = {"status": "solved", "optimum": len(row["moves"]), "planner": row["planner"],
                        "source": "sweep", "timeout": row.get("timeout"), "seconds": row.get("seconds"),
                        "moves": row["moves"]}
    return best


def run_gd(path: Path, timeout: float, max_mb: float) -> dict:
    """One ``tilt solve --planner gd`` process on the instance."""
    tilt = Path(sys.executable).parent / "tilt"
    proc = subprocess.run(
        [str(tilt), "solve", str(path), "--planner", "gd", "--timeout", str(timeout), "--max-mb", str(max_mb),
         "--json", "--quiet"], capture_output=True, text=True,
    )
    try:
        r = json.loads(proc.stdout)
    except json.JSONDecodeError:
        r = {"status": "error", "reason": (proc.stderr or proc.stdout).strip()[-200:]}
    solved = r.get("status") == "solved"
    return {"status": r.get("status"), "optimum": r.get("length") if solved else None, "planner": "gd",
            "source": "run", "timeout": timeout, "seconds": r.get("seconds"), "nodes": r.get("nodes"),
            "peak_mb": r.get("peak_mb"), "lower_bound": r.get("lower_bound"), "reason": r.get("reason"),
            **({"moves": r["moves"]} if solved else {}),
            "finished_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--max-mb", type=float, default=6000.0, help="memory budget of one gd run")
    args = ap.parse_args(argv)
    table = json.loads(OUT.read_text()) if OUT.exists() else {}
    for path in instances():
        if path.stem in table:
            continue
        row = from_sweep(path) or run_gd(path, args.timeout, args.max_mb)
        table[path.stem] = row
        OUT.write_text(json.dumps(dict(sorted(table.items())), indent=1) + "\n")
        print(f"{path.stem}: {row['status']} {row['optimum']} ({row['source']}, {row.get('seconds')} s)", flush=True)
    proved = sum(r["optimum"] is not None for r in table.values())
    print(f"{proved} of {len(table)} optima proved")
    return 0


if __name__ == "__main__":
    sys.exit(main())
