"""How a benchmark keeps its figures: a JSON record with its Markdown table beside it."""

from __future__ import annotations

import json
from pathlib import Path


def save(out: Path, result: dict, table: str) -> None:
    """Write ``out.json`` (the record) and ``out.md`` (``table``), and print the table."""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(result, indent=1) + "\n")
    out.with_suffix(".md").write_text(table)
    print(table)
