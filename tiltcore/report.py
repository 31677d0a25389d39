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
budget with the timeout only a cap) when the rows hold more than one. Shares count the runs of a series that were made; a
planner that cannot take an instance (``dfp`` without a seed) has no row for
it, so its share is over the instances it can take, as in the paper.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

from .bench.results import parse_rows, row_key
from .result import RUN_ENDS, Status

#: Planners in the paper's order, then ours; others follow alphabetically.
PLANNER_ORDER = ("bfs", "gd", "ggd", "mmp", "mmpt", "dfp", "rrt", "auto")

#: Table I of the paper: mean ± SD of GGD/GD plan length by board size (InstanceSet1, 600 s).
PAPER_TABLE_I = {20: (3.92, 3.97), 30: (3.67, 3.57), 40: (3.46, 2.82)}
#: The paper's mean GGD/GD length ratio over all board sizes (Sec. V-A).
PAPER_RATIO_MEAN = 3.76

#: Shares solved the paper reports (InstanceSet1, 600 s per run; DFP over seed instances only).
PAPER_SHARE_IS1 = {"dfp": 0.90}
#: Shares solved by the reference implementation with 10 s per run on this
#: machine on instances drawn like ``p1`` (bench/instances/README.md).
REFERENCE_SHARE_P1_10S = {"ggd": 0.45, "mmpt": 0.70, "dfp": 0.93}
#: The lowest share per target size the paper reports for InstanceSet2 (Sec. V-B, 600 s; DFP over seed instances).
PAPER_SHARE_IS2_FLOOR = {"dfp": 0.60}
#: Instance sets compared with the paper's InstanceSet2 rather than InstanceSet1.
IS2_SETS = frozenset({"p2", "instanceset2"})
#: What the paper says of InstanceSet2 (Sec. V-B), quoted beside our target-size table.
PAPER_IS2_NOTES = (
    "DFP's share solved does not fall under 60 % for any target size (seed instances only).",
    "GGD solved only 1 instance with target size 15.",
    "MMPT solves more than GGD; every planner's share falls as the target grows.",
)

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


# -- rows ----------------------------------------------------------------------------------


def load(paths: Sequence[str | Path]) -> list[dict]:
    """Rows of the given JSONL files; a run found twice counts once (the last row wins)."""
    rows: dict[tuple, dict] = {}
    for p in paths:
        for row in parse_rows(Path(p).read_bytes())[0]:
            if row.get("planner") and row.get("status"):
                rows[row_key(row)] = row
    return list(rows.values())


def planner_rank(name: str) -> tuple:
    return (PLANNER_ORDER.index(name), "") if name in PLANNER_ORDER else (len(PLANNER_ORDER), name)


def budget_of(row: dict) -> str:
    """What a run was given: ``2,000,000 nodes`` (its timeout only a cap) or ``10 s``."""
    nodes = row.get("max_nodes")
    return f"{int(nodes):,} nodes" if nodes is not None else f"{float(row.get('timeout') or 0):g} s"


def _budget_rank(row: dict) -> tuple:
    nodes = row.get("max_nodes")
    return (nodes is not None, int(nodes or 0), float(row.get("timeout") or 0))


def series_of(rows: Sequence[dict]) -> Callable[[dict], str]:
    """How rows are labelled: by planner, or planner@budget if several budgets occur."""
    if len({budget_of(r) for r in rows}) <= 1:
        return lambda r: str(r["planner"])
    return lambda r: f"{r['planner']}@{budget_of(r).replace(' s', 's').replace(' nodes', 'n')}"


def ordered_series(rows: Sequence[dict], label: Callable[[dict], str]) -> list[str]:
    seen = {label(r): (planner_rank(r["planner"]), _budget_rank(r)) for r in rows}
    return sorted(seen, key=lambda s: seen[s])


def solved(rows: Iterable[dict]) -> list[dict]:
    return [r for r in rows if r.get("status") == "solved"]


def peak(row: dict) -> float:
    """A run's peak memory in MB: the planner's own count, else the process's RSS."""
    return float(row.get("peak_mb") or row.get("max_rss_mb") or 0.0)


def share(rows: Sequence[dict]) -> dict:
    n = len(rows)
    k = len(solved(rows))
    return {"runs": n, "solved": k, "share": (k / n) if n else None}


def quartiles(values: Sequence[float]) -> dict:
    """Median, quartiles, mean, min and max (None for no values)."""
    if not values:
        return {"n": 0, "median": None, "q1": None, "q3": None, "mean": None, "min": None, "max": None}
    v = sorted(values)
    if len(v) == 1:
        q1 = q3 = v[0]
    else:
        q1, _, q3 = statistics.quantiles(v, n=4, method="inclusive")
    return {"n": len(v), "median": statistics.median(v), "q1": q1, "q3": q3, "mean": statistics.fmean(v),
            "min": v[0], "max": v[-1]}


def group_shares(rows: Sequence[dict], label: Callable[[dict], str], field: str) -> dict[str, dict[Any, dict]]:
    """Share solved per series and per value of ``field``."""
    groups: dict[str, dict[Any, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        if r.get(field) is not None:
            groups[label(r)][r[field]].append(r)
    return {s: {v: share(g) for v, g in sorted(by.items())} for s, by in groups.items()}


def length_ratios(rows: Sequence[dict]) -> dict[Any, list[float]]:
    """GGD/GD plan-length ratios per board size, over instances both solved at the same timeout."""
    lengths: dict[tuple, dict[str, int]] = defaultdict(dict)
    sizes: dict[tuple, Any] = {}
    for r in solved(rows):
        if r["planner"] in ("gd", "ggd"):
            k = (r.get("name"), r.get("digest"), float(r.get("timeout") or 0))
            lengths[k][r["planner"]] = int(r.get("length") or 0)
            sizes[k] = r.get("size")
    out: dict[Any, list[float]] = defaultdict(list)
    for k, d in lengths.items():
        if d.get("gd") and "ggd" in d:  # a zero-move plan has no ratio
            out[sizes[k]].append(d["ggd"] / d["gd"])
    return dict(sorted(out.items(), key=lambda kv: (kv[0] is None, kv[0] or 0)))


def mean_sd(values: Sequence[float]) -> tuple[float | None, float | None]:
    if not values:
        return None, None
    return statistics.fmean(values), (statistics.stdev(values) if len(values) > 1 else 0.0)


def summarise(rows: Sequence[dict]) -> dict:
    """Every number the report shows, as plain data."""
    label = series_of(rows)
    names = ordered_series(rows, label)
    by_series: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        by_series[label(r)].append(r)
    planners = {}
    for s in names:
        rs = by_series[s]
        statuses: dict[str, int] = defaultdict(int)
        for r in rs:
            statuses[r["status"]] += 1
        ok = solved(rs)
        planner = rs[0]["planner"]
        planners[s] = {
            **share(rs), "planner": planner, "timeout": float(rs[0].get("timeout") or 0), "statuses": dict(statuses),
            "seconds": quartiles([float(r.get("seconds") or 0) for r in ok]),
            "nodes": quartiles([float(r.get("nodes") or 0) for r in ok]),
            "capped": sum(1 for r in rs if r.get("capped")),
            "length": quartiles([float(r.get("length") or 0) for r in ok]),
            "peak_mb": quartiles([peak(r) for r in ok]),
            "peak_mb_all_max": max((peak(r) for r in rs), default=None),
            "unverified_solved": sum(1 for r in ok if not r.get("verified")),
            "reference_p1_10s": REFERENCE_SHARE_P1_10S.get(planner),
            "paper_is1": PAPER_SHARE_IS1.get(planner),
            "paper_is2_floor": PAPER_SHARE_IS2_FLOOR.get(planner),
        }
    ratios = length_ratios(rows)
    table_i = {}
    for size, vals in ratios.items():
        m, sd = mean_sd(vals)
        table_i[str(size)] = {"n": len(vals), "mean": m, "sd": sd, "paper": PAPER_TABLE_I.get(size)}
    for size, paper in PAPER_TABLE_I.items():
        table_i.setdefault(str(size), {"n": 0, "mean": None, "sd": None, "paper": paper})
    all_ratios = [v for vals in ratios.values() for v in vals]
    seed: dict[str, dict[str, Any]] = {}
    for s in names:
        rs = by_series[s]
        seed[s] = {}
        for key, fixed in (("seed", True), ("no_seed", False)):
            part = [r for r in rs if bool(r.get("fixed")) == fixed]
            seed[s][key] = {**share(part), "seconds": quartiles([float(r.get("seconds") or 0) for r in solved(part)])}
    instances = {(r.get("name"), r.get("digest")) for r in rows}
    ends = [float(r["finished_at"]) for r in rows if r.get("finished_at")]
    sets = {str(r.get("set")) for r in rows if r.get("set")}
    return {
        "conditions": {
            "load": quartiles([float(r["load"]) for r in rows if r.get("load") is not None]),
            "workers": len({r.get("worker") for r in rows if r.get("worker")}),
            "run_seconds": sum(float(r.get("wall_s") or r.get("seconds") or 0) for r in rows),
            "span_seconds": (max(ends) - min(ends)) if len(ends) > 1 else None,
        },
        "rows": len(rows),
        "instances": len(instances),
        "series": names,
        "timeouts": sorted({float(r.get("timeout") or 0) for r in rows}),
        "budgets": [budget_of(r) for r in sorted({budget_of(r): r for r in rows}.values(), key=_budget_rank)],
        "sets": sorted(sets),
        # Which of the paper's sets our figures stand beside: the second only for sets drawn like it.
        "compare_with": "instanceset2" if sets and sets <= IS2_SETS else "instanceset1",
        "planners": planners,
        "by_tiles": group_shares(rows, label, "tiles"),
        "by_size": group_shares(rows, label, "size"),
        "by_target_size": group_shares(rows, label, "target_size"),
        "by_extra": group_shares(rows, label, "extra"),
        "by_glues": group_shares(rows, label, "glues"),
        "table_i": dict(sorted(table_i.items(), key=lambda kv: _num(kv[0]))),
        "ratio_all": {"n": len(all_ratios), "mean": mean_sd(all_ratios)[0], "sd": mean_sd(all_ratios)[1],
                      "paper_mean": PAPER_RATIO_MEAN},
        "seed_vs_noseed": seed,
    }


def _num(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.inf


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


# -- plots -----------------------------------------------------------------------------------


def _figure(width: float = 7.0, height: float = 4.2, cols: int = 1) -> tuple[Any, Any]:
    """A figure on an Agg canvas (no pyplot state, no display) and its axes."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, cols)
    return fig, axes


def _save(fig: Any, path: Path) -> None:
    fig.savefig(path, dpi=110, format="png")


def _empty(ax: Any, text: str = "no data") -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="0.4")


def _markers() -> Iterable[str]:
    while True:
        yield from "osD^v<>ph*"


def plot_shares(groups: dict[str, dict[Any, dict]], names: Sequence[str], xlabel: str, path: Path) -> None:
    fig, ax = _figure()
    marks = _markers()
    drawn = False
    for n in names:
        by = groups.get(n, {})
        xs = [v for v in by if by[v]["runs"]]
        if not xs:
            continue
        ax.plot(xs, [100 * by[v]["share"] for v in xs], marker=next(marks), label=n)
        drawn = True
    ax.set_xlabel(xlabel)
    ax.set_ylabel("share solved (%)")
    ax.set_ylim(-3, 103)
    ax.grid(alpha=0.3)
    if drawn:
        ax.legend(fontsize="small", ncols=2)
    else:
        _empty(ax)
    _save(fig, path)


def plot_per_planner(summary: dict, path: Path) -> None:
    fig, ax = _figure()
    names = summary["series"]
    xs = range(len(names))
    ours = [100 * (summary["planners"][n]["share"] or 0) for n in names]
    ax.bar(xs, ours, color="tab:blue", label="this sweep")
    for i, n in enumerate(names):
        p = summary["planners"][n]
        ax.text(i, ours[i] + 1, f"{ours[i]:.0f}", ha="center", va="bottom", fontsize="small")
        if summary["compare_with"] == "instanceset2":
            if p["paper_is2_floor"] is not None:
                ax.plot([i - 0.4, i + 0.4], [100 * p["paper_is2_floor"]] * 2, color="tab:red", lw=2.5, ls="--",
                        label="paper, InstanceSet2, 600 s: lowest per target size")
            continue
        if p["reference_p1_10s"] is not None:
            ax.plot([i - 0.4, i + 0.4], [100 * p["reference_p1_10s"]] * 2, color="tab:orange", lw=2.5,
                    label="reference code, p1-like, 10 s")
        if p["paper_is1"] is not None:
            ax.plot([i], [100 * p["paper_is1"]], marker="*", ms=14, color="tab:red", ls="none", label="paper, InstanceSet1, 600 s")
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    # Above the 100 % line, so it never hides a bar.
    ax.legend(unique.values(), unique.keys(), fontsize="small", loc="upper left", ncols=3)
    ax.set_xticks(list(xs), names)
    ax.set_ylabel("share solved (%)")
    ax.set_yticks(range(0, 101, 20))
    ax.set_ylim(0, 122)
    ax.grid(axis="y", alpha=0.3)
    if not names:
        _empty(ax)
    _save(fig, path)


def plot_box(rows: Sequence[dict], names: Sequence[str], label: Callable[[dict], str], field: str, ylabel: str,
             path: Path, log: bool) -> None:
    fig, ax = _figure()
    data, shown = [], []
    for n in names:
        vals = [float(r.get(field) or 0) for r in solved(rows) if label(r) == n]
        if vals:
            data.append(vals)
            shown.append(f"{n}\n({len(vals)})")
    if data:
        ax.boxplot(data, tick_labels=shown, showfliers=False, showmeans=True,
                   meanprops={"marker": "o", "markerfacecolor": "white", "markeredgecolor": "black"})
        if log and all(min(v) > 0 for v in data):
            ax.set_yscale("log")
    else:
        _empty(ax, "no solved runs")
    ax.set_ylabel(ylabel)
    ax.grid(axis="y", alpha=0.3)
    _save(fig, path)


def plot_ratio(summary: dict, path: Path) -> None:
    fig, ax = _figure()
    sizes = list(summary["table_i"])
    xs = list(range(len(sizes)))
    w = 0.38
    ours = [summary["table_i"][k] for k in sizes]
    ax.bar([x - w / 2 for x in xs], [d["mean"] or 0 for d in ours], w, yerr=[d["sd"] or 0 for d in ours],
           capsize=4, color="tab:blue", label="this sweep (mean ± SD)")
    for x, d in zip(xs, ours):
        ax.text(x - w / 2, 0.05, f"n={d['n']}", ha="center", va="bottom", fontsize="x-small", color="white" if d["n"] else "0.3")
    papers = [summary["table_i"][k]["paper"] for k in sizes]
    ax.bar([x + w / 2 for x in xs], [p[0] if p else 0 for p in papers], w, yerr=[p[1] if p else 0 for p in papers],
           capsize=4, color="tab:gray", label="paper, Table I (mean ± SD)")
    ax.axhline(1.0, color="black", lw=0.8, ls=":")
    ax.set_xticks(xs, [f"{k}×{k}" for k in sizes])
    ax.set_xlabel("board size")
    ax.set_ylabel("GGD length / GD length")
    ax.legend(fontsize="small")
    ax.grid(axis="y", alpha=0.3)
    _save(fig, path)


def plot_memory(rows: Sequence[dict], names: Sequence[str], label: Callable[[dict], str], path: Path) -> None:
    fig, ax = _figure()
    marks = _markers()
    drawn = False
    for n in names:
        pts = [(float(r.get("seconds") or 0), peak(r)) for r in solved(rows) if label(r) == n]
        if pts:
            ax.scatter([p[0] for p in pts], [p[1] for p in pts], s=14, alpha=0.7, marker=next(marks), label=n)
            drawn = True
    ax.set_xlabel("runtime (s)")
    ax.set_ylabel("peak memory (MB)")
    ax.grid(alpha=0.3)
    if drawn:
        xs = [float(r.get("seconds") or 0) for r in solved(rows)]
        ys = [peak(r) for r in solved(rows)]
        if min(xs) > 0:
            ax.set_xscale("log")
        if min(ys) > 0:
            ax.set_yscale("log")
        ax.legend(fontsize="small", ncols=2)
    else:
        _empty(ax, "no solved runs")
    _save(fig, path)


def plot_seed(summary: dict, rows: Sequence[dict], label: Callable[[dict], str], path: Path) -> None:
    fig, (left, right) = _figure(10.0, 4.2, cols=2)
    names = summary["series"]
    xs = list(range(len(names)))
    w = 0.38
    for off, key, colour, text in ((-w / 2, "seed", "tab:green", "seed tile"), (w / 2, "no_seed", "tab:purple", "no seed tile")):
        vals = [summary["seed_vs_noseed"][n][key] for n in names]
        left.bar([x + off for x in xs], [100 * (v["share"] or 0) for v in vals], w, color=colour, label=text)
    left.set_xticks(xs, names)
    left.set_ylabel("share solved (%)")
    left.set_ylim(0, 105)
    left.legend(fontsize="small")
    left.grid(axis="y", alpha=0.3)
    data, pos, colours = [], [], []
    for i, n in enumerate(names):
        for off, fixed, colour in ((-w / 2, True, "tab:green"), (w / 2, False, "tab:purple")):
            vals = [float(r.get("seconds") or 0) for r in solved(rows) if label(r) == n and bool(r.get("fixed")) == fixed]
            if vals:
                data.append(vals)
                pos.append(i + off)
                colours.append(colour)
    if data:
        parts = right.boxplot(data, positions=pos, widths=w * 0.9, showfliers=False, patch_artist=True)
        for box, colour in zip(parts["boxes"], colours):
            box.set_facecolor(colour)
            box.set_alpha(0.6)
        if all(min(v) > 0 for v in data):
            right.set_yscale("log")
    else:
        _empty(right, "no solved runs")
    right.set_xticks(xs, names)
    right.set_xlim(-0.6, len(names) - 0.4)
    right.set_ylabel("runtime of solved runs (s)")
    right.grid(axis="y", alpha=0.3)
    _save(fig, path)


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
