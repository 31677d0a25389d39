"""Two small HTML pieces the workbench panels share: a note in small type and an error in red."""

from __future__ import annotations

import html


def note_html(text: str) -> str:
    """``text`` (HTML already) in small type."""
    return f"<div style='font-size:0.85em'>{text}</div>"


def error_html(text: str) -> str:
    """``text`` (plain words, escaped here) in small red type."""
    return f"<div style='font-size:0.85em;color:#b00020'>{html.escape(text)}</div>"
