"""The planner sweeps behind the README's results: ``tilt bench`` then ``tilt report``, per set.

Each set runs every planner that suits it at the set's time limit, one run
per process, into ``bench/results/sweep/SET.jsonl`` (resumable: rows
already there are kept), then writes the report beside it. Not a test: the
figures depend on the machine and its load, which every row records.

    .venv/bin/python bench/planners.py [--sets p1 p2 p3] [--workers 1] [--planner NAME ...]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tiltcore import cli

HERE = Path(__file__).resolve().parent
SETS = {
    "p1": (10.0, ["bfs", "gd", "ggd", "mmp", "mmpt", "dfp", "rrt", "auto"]),
    "p2": (20.0, ["bfs", "gd", "ggd", "mmp", "mmpt", "dfp", "rrt", "auto"]),
    "p3": (60.0, ["bfs", "gd", "ggd", "mmp", "mmpt", "dfp", "rrt", "auto"]),
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", nargs="+", choices=sorted(SETS), default=["p1", "p2"])
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--planner", nargs="+", action="extend", help="instead of the set's planners")
    args = ap.parse_args(argv)
    for name in args.sets:
        timeout, planners = SETS[name]
        out = HERE / "results" / "sweep" / f"{name}.jsonl"
        code = cli.main(["bench", str(HERE / "instances" / name), "--planner", *(args.planner or planners),
                         "--timeout", str(timeout), "--workers", str(args.workers), "--out", str(out)])
        if code:
            return code
        code = cli.main(["report", str(out), "-o", str(out.with_suffix(""))])
        if code:
            return code
    return 0


if __name__ == "__main__":
    sys.exit(main())
