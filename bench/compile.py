"""Cold-compile benchmark: the CPU seconds a fresh install spends compiling the kernels, kernel by kernel.

Warms every built-in planner (``tiltcore.warm``) in a child process whose
numba cache is an empty temporary folder, so every kernel compiles, and
records the CPU time of each compiled kernel (numba's compile events; a
kernel's own time, without the kernels it calls that compile separately)
in bench/results/compile.json and compile.md. With ``--processes 2`` it
also times the parallel warm-up ``make run`` and ``make test`` use.

    .venv/bin/python bench/compile.py [--processes 2]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from record import save

HERE = Path(__file__).resolve().parent
#: The figure of issue 24: a cold compile on one core before the work on it, and the target (half of it).
BEFORE_S, TARGET_S = 330.0, 165.0

#: Run in the child: warm every planner, then print each kernel's compile CPU as JSON.
CHILD = """
import json, sys, time
from numba.core import event

class Kernels(event.Listener):
    def __init__(self):
        self.stack, self.own = [], {}
    def on_start(self, ev):
        self.stack.append([ev.data["dispatcher"].py_func.__qualname__, time.process_time(), 0.0])
    def on_end(self, ev):
        name, start, inner = self.stack.pop()
        took = time.process_time() - start
        self.own[name] = self.own.get(name, 0.0) + took - inner
        if self.stack:
            self.stack[-1][2] += took

kernels = Kernels()
event.register("numba:compile", kernels)
from tiltcore import warm
start = time.process_time()
warm.warm()
print(json.dumps({"cpu_s": time.process_time() - start, "kernels": kernels.own}))
"""


def cold_env(cache: str) -> dict:
    return {**os.environ, "NUMBA_CACHE_DIR": cache}


def one_process() -> dict:
    """Per-kernel compile CPU of a cold warm-up in one process."""
    with tempfile.TemporaryDirectory(prefix="tilt-cold-") as cache:
        out = subprocess.run([sys.executable, "-c", CHILD], env=cold_env(cache), capture_output=True, text=True,
                             check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def parallel(processes: int) -> dict:
    """Wall and CPU seconds of the cold warm-up over ``processes`` processes (as ``make run`` does)."""
    code = f"from tiltcore import warm; warm.warm(processes={processes})"
    with tempfile.TemporaryDirectory(prefix="tilt-cold-") as cache:
        before, start = os.times(), time.perf_counter()
        subprocess.run([sys.executable, "-c", code], env=cold_env(cache), check=True, capture_output=True)
        wall, after = time.perf_counter() - start, os.times()
    cpu = (after.children_user - before.children_user) + (after.children_system - before.children_system)
    return {"processes": processes, "wall_s": round(wall, 1), "cpu_s": round(cpu, 1)}


def markdown(r: dict) -> str:
    top = sorted(r["kernels"].items(), key=lambda kv: -kv[1])
    lines = [
        "# Cold compile",
        "",
        f"Every built-in planner warmed once with an empty kernel cache, Python {r['machine']['python']}, "
        f"{r['machine']['cpus']} cores: **{r['cpu_s']:.0f} s of CPU in one process** "
        f"({BEFORE_S:.0f} s before issue 24, target {TARGET_S:.0f} s).",
    ]
    if r.get("parallel"):
        p = r["parallel"]
        lines.append(f"Over {p['processes']} processes (as `make run` and `make test` warm): {p['wall_s']} s wall, "
                     f"{p['cpu_s']} s of CPU.")
    lines += ["", "| kernel | compile CPU s |", "|---|---|"]
    rest = sum(v for _, v in top[8:])
    lines += [f"| `{name}` | {cpu:.1f} |" for name, cpu in top[:8]]
    lines.append(f"| {len(top) - 8} others | {rest:.1f} |")
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--processes", type=int, default=0, help="also time the warm-up over this many processes")
    ap.add_argument("--out", default=str(HERE / "results" / "compile"))
    args = ap.parse_args()
    result = {"machine": {"python": platform.python_version(), "cpus": os.cpu_count()}, **one_process()}
    result["cpu_s"] = round(result["cpu_s"], 1)
    result["kernels"] = {k: round(v, 2) for k, v in result["kernels"].items()}
    if args.processes > 1:
        result["parallel"] = parallel(args.processes)
    out = Path(args.out)
    save(out, result, markdown(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
