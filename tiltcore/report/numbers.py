"""The numbers of a sweep report: rows read and grouped into series, shares, quartiles, ratios.

Also the figures of the paper (and of the reference code on this machine)
that the report sets beside ours.
"""

from __future__ import annotations

import math
import statistics
from collections import defaultdict
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

from ..bench.results import parse_rows, row_key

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
