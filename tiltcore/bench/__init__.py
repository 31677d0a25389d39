"""Sweeps (``tilt bench``): planners x instance files -> one JSONL row per run, resumable.

- :mod:`.instances`: finding instance files and the parameters their rows carry.
- :mod:`.results`: the append-only results file.
- :mod:`.sweep`: planning the runs, doing them through :mod:`tiltcore.runs`, writing rows.
"""

from .instances import BenchError, Entry, find_instance_files, instance_params, load_entries
from .results import KEY_FIELDS, RESULT_FIELDS, ResultsFile, parse_rows, read_rows, row_key
from .sweep import Run, StopFlag, SweepReport, default_workers, main, make_row, plan_runs, sweep

__all__ = [
    "BenchError", "Entry", "KEY_FIELDS", "RESULT_FIELDS", "ResultsFile", "Run", "StopFlag", "SweepReport",
    "default_workers", "find_instance_files", "instance_params", "load_entries", "main", "make_row",
    "parse_rows", "plan_runs", "read_rows", "row_key", "sweep",
]
