"""An unseen sample drawn like a kept set: the same parameters, new boards, tiles and glues.

For every instance of ``bench/instances/SET/manifest.json`` this draws one
with the same board kind, size, target size, extra tiles, glue count and
seed variant from tiltcore's own generator (the paper's Sec. IV-A), with a
seed derived from the set and the file name, and writes it to
``bench/instances/SET_unseen/`` (files already there are kept). Then run
the planners on it, e.g.

    .venv/bin/python bench/unseen.py --set p2
    tilt bench bench/instances/p2_unseen --planner auto --timeout 20 --workers 1 \\
        --out bench/results/sweep/p2_unseen.jsonl
"""

from __future__ import annotations

import argparse
import json
import zlib
from dataclasses import replace
from pathlib import Path

from tiltcore import formats
from tiltcore.generate import ParameterError, generate

HERE = Path(__file__).resolve().parent


def draw(set_name: str, tries: int = 5) -> list[str]:
    """Write the unseen sample of ``set_name``; returns the files written."""
    manifest = json.loads((HERE / "instances" / set_name / "manifest.json").read_text())
    out = HERE / "instances" / f"{set_name}_unseen"
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for member in manifest["instances"]:
        fixed = member["fixed"] == "fixed"
        base = Path(member["file"]).stem.rsplit("_", 1)[0]
        for k in range(2, 2 + tries):  # variant 1 is the kept set's own
            stem = f"{base}_{k}"
            path = out / f"{stem}.json"
            if path.exists():
                break
            seed = zlib.crc32(f"{set_name}_unseen:{stem}".encode()) & 0x7FFFFFFF
            try:
                inst = generate(member["board"], member["size"], member["target"], member["extra"], member["glues"],
                                fixed, seed, name=stem)
            except ParameterError:
                continue  # no place for the target or tiles on this board: the next variant
            formats.save(replace(inst, meta={**inst.meta, "set": f"{set_name}_unseen"}), path, to="reference")
            written.append(path.name)
            break
    return written


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", default="p2", help="a folder of bench/instances with a manifest.json")
    args = ap.parse_args()
    for name in draw(args.set):
        print(name)


if __name__ == "__main__":
    main()
