"""The instances of a sweep: finding the files, loading them, the parameters their rows carry."""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from .. import formats
from ..model import Instance

#: Instance file names as the paper's sets (and tilt generate --set) write them.
NAME_PATTERN = re.compile(
    r"^(?P<board>cave|maze)_(?P<target_size>\d+)_(?P<size>\d+)_(?P<extra>\d+)_(?P<glues>\d+)"
    r"_(?P<fixed>fixed|notfixed)_(?P<index>s?\d+)$"
)


class BenchError(ValueError):
    """Bad input to a sweep: no instances, an unknown planner, a locked output file."""


@dataclass
class Entry:
    """One instance file of a sweep, loaded, with the parameters its rows carry."""

    path: str
    instance: Instance
    digest: str
    params: dict


def find_instance_files(paths: Sequence[str]) -> tuple[list[Path], list[str]]:
    """Instance files named by ``paths`` (files, or folders searched for ``*.json``).

    Returns the files and notes about what was passed over. Manifests and
    other JSON files in a folder that are not instances are skipped; a file
    named explicitly must be an instance.
    """
    files: list[Path] = []
    notes: list[str] = []
    for p in paths:
        path = Path(p)
        if path.is_dir():
            found = sorted(q for q in path.rglob("*.json") if q.name != "manifest.json" and not q.name.startswith("."))
            if not found:
                notes.append(f"{p}: no *.json instance files in this folder")
            files.extend(found)
        elif path.is_file():
            files.append(path)
        else:
            raise BenchError(f"{p}: no such file or folder")
    seen: set[str] = set()
    unique = []
    for f in files:
        key = str(f.resolve())
        if key not in seen:
            seen.add(key)
            unique.append(f)
    return unique, notes


def instance_params(path: str | Path, instance: Instance) -> dict:
    """Parameters of an instance for its rows: from the file's meta, its name, the instance.

    Counts that the instance itself fixes (tiles, target size, extra tiles,
    seed, board extent) come from it; the generator's parameters (board type,
    size, glue count, index or seed, set) from ``meta`` if the generator
    recorded them, else from a file name of the paper's pattern.
    """
    stem = Path(path).stem
    meta = instance.meta or {}
    m = NAME_PATTERN.match(stem)
    named = m.groupdict() if m else {}
    b = instance.board
    board = meta.get("board_type") or named.get("board")
    size = meta.get("size") or (int(named["size"]) if named else max(b.width, b.height))
    glues = meta.get("glues") or (int(named["glues"]) if named else len(_labels(instance)))
    index = named.get("index") if named else None
    return {
        "board": board,
        "size": int(size),
        "width": b.width,
        "height": b.height,
        "target_size": len(instance.target),
        "extra": instance.extra_tiles,
        "tiles": len(instance.tiles),
        "glues": int(glues),
        "fixed": instance.has_seed,
        "index": index,
        "seed": meta.get("seed"),
        "set": meta.get("set") or Path(path).resolve().parent.name,
    }


def _labels(instance: Instance) -> set[str]:
    return {g for t in instance.tiles for g in t.glues if g is not None}


def load_entries(paths: Sequence[str]) -> tuple[list[Entry], list[str]]:
    """Load every instance file of a sweep; notes say which files in folders were not instances."""
    files, notes = find_instance_files(paths)
    explicit = {str(Path(p).resolve()) for p in paths if Path(p).is_file()}
    entries = []
    for f in files:
        data = f.read_bytes()
        try:
            inst = formats.loads(data, str(f))
        except formats.FormatError as e:
            if str(f.resolve()) in explicit:
                raise BenchError(str(e)) from None
            notes.append(f"skipped {f}: not an instance ({e.problem})")
            continue
        digest = "sha256:" + hashlib.sha256(data).hexdigest()[:16]
        entries.append(Entry(str(f), inst, digest, instance_params(f, inst)))
    return entries, notes
