"""Tables and plots of sweep results (``tilt report``), beside the paper's figures.

Reads the JSONL rows ``tilt bench`` writes and produces, in one folder:

- ``summary.md``: runs and share solved per planner, share solved by number
  of tiles, board size and target size, runtime and plan length of solved
  runs, the GGD/GD plan-length ratio by board size next to the paper's
  Table I, seed versus no seed, peak memory; with the figures the paper (or
  the reference code on this machine) reports beside ours.
- ``summary.json``: the same numbers for scripts.
- PNG plots drawn with matplotlib's Agg backend (no display needed), named
  in :data:`FIGURES`.

A *series* is a planner, or a planner at a budget (a timeout, or a node
budget with the timeout only a cap) when the rows hold more than one.
Shares count the runs of a series that were made; a planner that cannot
take an instance (``dfp`` without a seed) has no row for it, so its share
is over the instances it can take, as in the paper. The numbers come from
numbers.py, the plots from plots.py.
"""


from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Iterable, Sequence

from ..result import RUN_ENDS, Status
from .numbers import (  # noqa: F401 -- the numbers' names stay importable from here
    IS2_SETS, PAPER_IS2_NOTES, PAPER_RATIO_MEAN, PAPER_SHARE_IS1, PAPER_SHARE_IS2_FLOOR, PAPER_TABLE_I,
    PLANNER_ORDER, REFERENCE_SHARE_P1_10S, budget_of, group_shares, length_ratios, load, mean_sd, ordered_series,
    peak, planner_rank, quartiles, series_of, share, solved, summarise,
)
from .plots import plot_box, plot_memory, plot_per_planner, plot_ratio, plot_seed, plot_shares

#: The PNG files a report writes, and what each shows.
FIGURES = {
    "solved_per_planner.png": "Share solved per planner, with the paper's and the reference code's figures",
    "solved_by_tiles.png": "Share solved against the number of tiles",
    "solved_by_board_size.png": "Share solved against the board size",
    "solved_by_target_size.png": "Share solved against the target shape size",
    "runtime_box.png": "Runtime of solved runs (box plot, outliers omitted, white dot = mean)",
    "length_box.png": "Plan length of solved runs (box plot, outliers omitted, white dot = mean)",
    "ggd_gd_ratio.png": "GGD/GD plan-length ratio by board size, ours beside the paper's Table I",
    "memory_vs_runtime.png": "Peak memory against runtime of solved runs",
    "seed_vs_noseed.png": "Seed versus no seed: share solved and runtime of solved runs",
}


# -- Markdown --------------------------------------------------------------------------------


def pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.1f} %"


def frac(d: dict) -> str:
    """``45.0 % (18/40)``, or a dash for no runs."""
    return "–" if not d or not d.get("runs") else f"{pct(d['share'])} ({d['solved']}/{d['runs']})"


def num(x: float | None, digits: int = 2) -> str:
    return "–" if x is None else f"{x:.{digits}f}"


def span(q: dict, digits: int) -> str:
    """``q1 – q3`` of a quartiles dict, or a dash."""
    return "–" if not q["n"] else f"{num(q['q1'], digits)} – {num(q['q3'], digits)}"


def table(head: Sequence[str], body: Iterable[Sequence[Any]]) -> list[str]:
    out = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in body]
    return out


def _share_table(groups: dict[str, dict[Any, dict]], names: Sequence[str], what: str) -> list[str]:
    values = sorted({v for by in groups.values() for v in by})
    if not values:
        return ["(no rows carry this field)"]
    return table([what, *names], ([v, *(frac(groups.get(s, {}).get(v, {})) for s in names)] for v in values))


def _budgets_text(s: dict) -> str:
    """``timeout 10 s`` or ``2,000,000 nodes (the timeout only a cap)``, for the report's first line."""
    budgets = s.get("budgets") or [f"{t:g} s" for t in s["timeouts"]]
    if all(b.endswith(" s") for b in budgets):
        return "timeout " + ", ".join(budgets)
    return ", ".join(budgets) + " (a node budget repeats on any machine; its timeout only a cap)"


def markdown(summary: dict, title: str, sources: Sequence[str]) -> str:
    """The report as Markdown (figures linked from the same folder)."""
    s = summary
    names = s["series"]
    lines = [f"# {title}", ""]
    lines.append(f"{s['rows']} runs on {s['instances']} instances from {', '.join(f'`{p}`' for p in sources)};"
                 f" {_budgets_text(s)} per run"
                 + (f"; instance set {', '.join(s['sets'])}" if s["sets"] else "") + ".")
    c = s.get("conditions") or {}
    load = c.get("load") or {}
    if load.get("n"):
        lines += ["", f"Conditions: load average (1 min) when runs ended median {load['median']:.1f}, max {load['max']:.1f};"
                  f" {c['workers']} worker(s); {c['run_seconds'] / 60:.1f} min of runs"
                  + (f" over {c['span_seconds'] / 60:.1f} min" if c.get("span_seconds") else "")
                  + ". Runtimes depend on the machine and on what else it was doing."]
    lines += ["", "## Solved per planner", ""]
    is2 = s["compare_with"] == "instanceset2"
    if is2:
        lines += ["Share of runs solved. *Paper, InstanceSet2, 600 s, lowest per target size*: Sec. V-B of the paper."
                  " DFP runs only on instances with a seed tile.", ""]
        refs = [("paper, InstanceSet2, 600 s, lowest per target size", "paper_is2_floor")]
    else:
        lines += ["Share of runs solved. *Reference, p1-like, 10 s*: the 2023 reference implementation with 10 s per"
                  " instance on this machine, on instances drawn like `p1` (bench/instances/README.md). *Paper,"
                  " InstanceSet1, 600 s*: Sec. V-A of the paper. DFP runs only on instances with a seed tile.", ""]
        refs = [("reference, p1-like, 10 s", "reference_p1_10s"), ("paper, InstanceSet1, 600 s", "paper_is1")]
    shown = [str(st) for st in RUN_ENDS if st not in (Status.SOLVED, Status.CANCELLED)]
    body = []
    for n in names:
        p = s["planners"][n]
        st = p["statuses"]
        body.append([n, p["runs"], p["solved"], pct(p["share"]), *(st.get(k, 0) for k in shown),
                     *(pct(p[key]) for _, key in refs)])
    lines += table(["planner", "runs", "solved", "share", *shown, *(head for head, _ in refs)], body)
    unverified = sum(p["unverified_solved"] for p in s["planners"].values())
    lines += ["", f"Every solved plan was replayed and checked: {unverified} unverified." if not unverified
              else f"**{unverified} solved runs are not marked verified.**"]

    lines += ["", "## Share solved by number of tiles", "",
              "All tiles on the board, the seed included, as on the paper's InstanceSet1 plots.", ""]
    lines += _share_table(s["by_tiles"], names, "tiles")
    lines += ["", "## Share solved by board size", ""]
    lines += _share_table(s["by_size"], names, "board size")
    lines += ["", "## Share solved by target shape size", "",
              "The paper groups InstanceSet2 this way (Sec. V-B): " + " ".join(PAPER_IS2_NOTES), ""]
    lines += _share_table(s["by_target_size"], names, "target size")
    lines += ["", "## Share solved by extra tiles and by glue count", ""]
    lines += _share_table(s["by_extra"], names, "extra tiles")
    lines += [""]
    lines += _share_table(s["by_glues"], names, "glues")

    lines += ["", "## Runtime and plan length of solved runs", ""]
    body = []
    for n in names:
        p = s["planners"][n]
        t, ln, nd = p["seconds"], p["length"], p.get("nodes") or quartiles([])
        body.append([n, t["n"], num(nd["median"], 0), num(t["median"], 3), span(t, 3), num(t["max"], 2),
                     num(ln["median"], 0), span(ln, 0), num(ln["mean"], 1), p.get("capped", 0)])
    lines += ["Nodes are the work a run did, the same on any machine; seconds are this machine's. *Capped*: runs"
              " the timeout cut short.", ""]
    lines += table(["planner", "solved", "median nodes", "median s", "quartiles s", "max s", "median length",
                    "quartiles length", "mean length", "capped"], body)

    lines += ["", "## GGD / GD plan length by board size (the paper's Table I)", "",
              "Mean ± SD of the ratio of GGD's plan length to GD's on instances both solved.", ""]
    body = []
    for size, d in s["table_i"].items():
        paper = d["paper"]
        ours = f"{num(d['mean'])} ± {num(d['sd'])}" if d["n"] else "–"
        body.append([f"{size} × {size}", ours, d["n"], f"{paper[0]:.2f} ± {paper[1]:.2f}" if paper else "–"])
    ra = s["ratio_all"]
    body.append(["all", f"{num(ra['mean'])} ± {num(ra['sd'])}" if ra["n"] else "–", ra["n"], f"{PAPER_RATIO_MEAN:.2f}"])
    lines += table(["board size", "ours", "instances", "paper"], body)

    lines += ["", "## Seed versus no seed", "",
              "The paper (Sec. V-A) finds instances with a fixed seed tile solved faster by GGD, MMPT and RRT.", ""]
    body = []
    for n in names:
        d = s["seed_vs_noseed"][n]
        body.append([n, frac(d["seed"]), frac(d["no_seed"]), num(d["seed"]["seconds"]["median"], 3),
                     num(d["no_seed"]["seconds"]["median"], 3)])
    lines += table(["planner", "solved, seed", "solved, no seed", "median s, seed", "median s, no seed"], body)

    lines += ["", "## Peak memory", "",
              "MB at the peak of solved runs (the planner's own count of its search structures). The paper reports"
              " up to about 8 GB (GGD) and 9 GB (MMPT) at 600 s, and two orders of magnitude less for RRT.", ""]
    body = []
    for n in names:
        p = s["planners"][n]["peak_mb"]
        body.append([n, num(p["median"], 1), num(p["max"], 1), num(s["planners"][n]["peak_mb_all_max"], 1)])
    lines += table(["planner", "median MB, solved", "max MB, solved", "max MB, all runs"], body)

    lines += ["", "## Figures", ""]
    for fname, what in FIGURES.items():
        lines += [f"![{what}]({fname})", f"*{what}.*", ""]
    return "\n".join(lines).rstrip() + "\n"


def write_report(paths: Sequence[str | Path], out_dir: str | Path, title: str | None = None) -> dict:
    """Write summary.md, summary.json and every figure of FIGURES into ``out_dir``; return the summary."""
    rows = load(paths)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = summarise(rows)
    label = series_of(rows)
    names = summary["series"]
    sources = [str(p) for p in paths]
    title = title or "Sweep report: " + ", ".join(Path(p).name for p in paths)
    (out / "summary.md").write_text(markdown(summary, title, sources))
    (out / "summary.json").write_text(json.dumps(summary, indent=1, default=str) + "\n")
    plot_per_planner(summary, out / "solved_per_planner.png")
    plot_shares(summary["by_tiles"], names, "number of tiles", out / "solved_by_tiles.png")
    plot_shares(summary["by_size"], names, "board size (cells per side)", out / "solved_by_board_size.png")
    plot_shares(summary["by_target_size"], names, "target shape size (tiles)", out / "solved_by_target_size.png")
    plot_box(rows, names, label, "seconds", "runtime of solved runs (s)", out / "runtime_box.png", log=True)
    plot_box(rows, names, label, "length", "plan length of solved runs (steps)", out / "length_box.png", log=False)
    plot_ratio(summary, out / "ggd_gd_ratio.png")
    plot_memory(rows, names, label, out / "memory_vs_runtime.png")
    plot_seed(summary, rows, label, out / "seed_vs_noseed.png")
    return summary


def main(args: argparse.Namespace) -> int:
    """``tilt report``: the summary and plots of one or more results files."""
    missing = [p for p in args.results if not Path(p).is_file()]
    if missing:
        print(f"tilt report: {missing[0]}: no such file", file=sys.stderr)
        return 2
    summary = write_report(args.results, args.output, getattr(args, "title", None))
    if not summary["rows"]:
        print(f"tilt report: no rows in {', '.join(args.results)}; wrote an empty report", file=sys.stderr)
    print(f"tilt report: {summary['rows']} runs of {len(summary['series'])} planners -> {args.output}/summary.md"
          f" and {len(FIGURES)} plots", file=sys.stderr)
    return 0
