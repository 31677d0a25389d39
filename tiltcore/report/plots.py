"""The PNG plots of a sweep report, drawn with matplotlib's Agg backend (no display needed)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

from .numbers import peak, solved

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
