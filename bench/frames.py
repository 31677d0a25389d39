"""Long plans through the API: store a 5,000-step plan on a 160x160 board, then fetch it and page its frames.

Prints and records (bench/results/frames.{json,md}) the seconds to store
the result, fetch the solution, fetch each page of frames (the largest the
route allows), and walk all of them, with the load average beside them.
Not a test: the figures depend on the machine.

    .venv/bin/python bench/frames.py [--steps 5000]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import statistics
import tempfile
import time
from pathlib import Path

from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from tiltcore import formats

HERE = Path(__file__).resolve().parent
BOARD = HERE / "instances" / "p3" / "cave_30_160_0_1_fixed_1.json"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    args = ap.parse_args()
    rng = random.Random(1)
    moves = "".join(rng.choice("NESW") for _ in range(args.steps))
    with tempfile.TemporaryDirectory() as tmp:
        settings = Settings.from_env({}, db=Path(tmp) / "tilt.db", viewer=False, workers=1)
        with TestClient(create_app(settings)) as c:
            doc = json.loads(BOARD.read_text())
            bid = c.post("/api/boards", json=doc).json()["id"]
            job = c.post("/api/jobs", json={"board_id": bid, "planner": "ggd", "timeout_s": 0.01}).json()
            while c.get(f"/api/jobs/{job['id']}").json()["status"] in ("queued", "running"):
                time.sleep(0.05)
            from app.store import Store

            store = Store(settings.db).open()
            t = time.perf_counter()
            store.conn().execute("UPDATE jobs SET status = 'running' WHERE id = ?", (job["id"],))
            store.finish_job(job["id"], "solved", None, {"status": "solved", "moves": moves, "length": len(moves),
                                                          "verified": True, "planner": "ggd"})
            stored = time.perf_counter() - t
            t = time.perf_counter()
            sol = c.get(f"/api/jobs/{job['id']}/solution")
            solution = time.perf_counter() - t
            assert sol.status_code == 200, sol.text
            pages, offset, total = [], 0, args.steps + 1
            while offset < total:
                t = time.perf_counter()
                r = c.get(f"/api/jobs/{job['id']}/frames", params={"offset": offset, "limit": 1000})
                pages.append(time.perf_counter() - t)
                assert r.status_code == 200, r.text
                offset += len(r.json()["frames"])
            store.close()
    tiles = len(formats.load(BOARD).tiles)
    out = {
        "board": BOARD.name, "tiles": tiles, "steps": args.steps, "store_s": round(stored, 4),
        "solution_s": round(solution, 4), "pages": len(pages), "page_limit": 1000,
        "page_s_median": round(statistics.median(pages), 4), "page_s_max": round(max(pages), 4),
        "all_frames_s": round(sum(pages), 3), "load": round(os.getloadavg()[0], 2),
    }
    print(json.dumps(out))
    (HERE / "results" / "frames.json").write_text(json.dumps(out, indent=1) + "\n")
    (HERE / "results" / "frames.md").write_text(
        f"# Long plans through the API\n\n{args.steps}-step plan on {BOARD.name} (160x160, {tiles} tiles), in-process"
        f" client (bench/frames.py), load average {out['load']} (the machine was shared):\n\n"
        "| what | seconds |\n|---|---|\n"
        f"| store the result | {out['store_s']} |\n| GET solution | {out['solution_s']} |\n"
        f"| GET frames, one page of 1,000 (median of {len(pages)}) | {out['page_s_median']} |\n"
        f"| the slowest page | {out['page_s_max']} |\n| every frame, page by page | {out['all_frames_s']} |\n")


if __name__ == "__main__":
    main()
