"""How fast plans render to GIF and MP4, on one core.

Plans are random move strings replayed by the simulator on instances of
bench/instances: 222 steps on a 40x40 board (GIF, also with smooth motion)
and 2,000 steps on a 120x120 board (GIF and MP4). The process (and ffmpeg,
its child) is pinned to one CPU; CPU seconds include the child's. The
machine may be shared: the 1-minute load average before and after each run
is recorded beside the figures.

    .venv/bin/python bench/render.py            # writes bench/results/render.md and .json
"""

from __future__ import annotations

import json
import os
import platform
import random
import resource
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tiltcore import formats, render  # noqa: E402

RESULTS = ROOT / "bench" / "results"
CASES = [
    # (name, instance, steps, format, smooth, limit in seconds named by the issue)
    ("222 steps, 40x40, GIF", "bench/instances/p1/cave_6_40_3_2_fixed_1.json", 222, "gif", 0, 10),
    ("222 steps, 40x40, GIF, smooth 3", "bench/instances/p1/cave_6_40_3_2_fixed_1.json", 222, "gif", 3, None),
    ("222 steps, 40x40, MP4", "bench/instances/p1/cave_6_40_3_2_fixed_1.json", 222, "mp4", 0, None),
    ("2,000 steps, 120x120, GIF", "bench/instances/p2/cave_13_120_5_5_notfixed_1.json", 2000, "gif", 0, 60),
    ("2,000 steps, 120x120, MP4", "bench/instances/p2/cave_13_120_5_5_notfixed_1.json", 2000, "mp4", 0, 60),
]


def cpu() -> float:
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def moves_for(steps: int, seed: int = 13) -> str:
    rng = random.Random(seed)
    return "".join(rng.choice("NESW") for _ in range(steps))


def run(name: str, path: str, steps: int, fmt: str, smooth: int, limit: float | None) -> dict:
    inst = formats.load(ROOT / path)
    moves = moves_for(steps)
    render.animation_bytes(inst, moves[:5], fmt)  # load the kernels and the font once
    load_before = os.getloadavg()[0]
    ticks: list[int] = []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / f"plan.{fmt}"
        c0, w0 = cpu(), time.perf_counter()
        plan = render.plan_of(inst, moves)
        c1, w1 = cpu(), time.perf_counter()
        info = render.write_animation(inst, plan, out, fps=10, smooth=smooth,
                                      progress=lambda d, t: ticks.append(d) if d % 500 == 0 or d == t else None)
        c2, w2 = cpu(), time.perf_counter()
        size = out.stat().st_size
    row = {
        "case": name, "instance": path, "steps": steps, "format": fmt, "smooth": smooth,
        "board": f"{inst.board.width}x{inst.board.height}", "tiles": len(inst.tiles),
        "frames": info["frames"], "pixels": f"{info['width']}x{info['height']}", "bytes": size,
        "replay_cpu_s": round(c1 - c0, 3), "render_cpu_s": round(c2 - c1, 3),
        "cpu_s": round(c2 - c0, 3), "wall_s": round(w2 - w0, 3),
        "ms_per_frame": round(1000 * (w2 - w1) / info["frames"], 2),
        "limit_s": limit, "within": None if limit is None else (w2 - w0) <= limit,
        "load_before": round(load_before, 2), "load_after": round(os.getloadavg()[0], 2),
        "progress_reports": len(ticks),
    }
    print(f"{name:34s} {row['frames']:5d} frames {row['pixels']:>8s}  cpu {row['cpu_s']:6.2f} s  "
          f"wall {row['wall_s']:6.2f} s  ({row['ms_per_frame']:.1f} ms/frame, {size / 1e6:.1f} MB)  "
          f"load {row['load_before']:.2f} -> {row['load_after']:.2f}", flush=True)
    return row


def main() -> int:
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[-1]})
        pinned = True
    except (AttributeError, OSError):
        pinned = False
    rows = [run(*case) for case in CASES]
    meta = {"when": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "machine": platform.processor() or platform.machine(),
            "cores": os.cpu_count(), "pinned_to_one_cpu": pinned, "python": platform.python_version()}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "render.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=2) + "\n")
    lines = [
        "# Rendering plans to GIF and MP4",
        "",
        f"`bench/render.py`, {meta['when']}, on one CPU of {meta['cores']} (the process and its ffmpeg child pinned"
        " to it). Plans are random move strings replayed by the simulator; the width is the default (640 pixels"
        " wide, about), 10 frames per second. CPU seconds include ffmpeg's. The machine is shared with other"
        " work: the 1-minute load average before and after each run stands beside it.",
        "",
        "| case | board, tiles | frames | pixels | CPU s | wall s | ms/frame | size | limit | load |",
        "| --- | --- | ---: | --- | ---: | ---: | ---: | ---: | --- | --- |",
    ]
    for r in rows:
        limit = "" if r["limit_s"] is None else f"{r['limit_s']} s: {'met' if r['within'] else 'missed'}"
        lines.append(f"| {r['case']} | {r['board']}, {r['tiles']} | {r['frames']} | {r['pixels']} | {r['cpu_s']:.2f} |"
                     f" {r['wall_s']:.2f} | {r['ms_per_frame']:.1f} | {r['bytes'] / 1e6:.1f} MB | {limit} |"
                     f" {r['load_before']:.2f} -> {r['load_after']:.2f} |")
    lines += ["", "Replaying the plan (simulator frames) is part of the CPU and wall figures: "
              + ", ".join(f"{r['replay_cpu_s']:.2f} s for {r['steps']} steps" for r in rows[::3]) + ".", ""]
    (RESULTS / "render.md").write_text("\n".join(lines))
    print(f"wrote {RESULTS / 'render.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
