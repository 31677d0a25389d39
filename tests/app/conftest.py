"""Fixtures of the service tests; the helpers live in service_support.py."""

from __future__ import annotations

import sys
from pathlib import Path

_here = str(Path(__file__).resolve().parent)
if _here not in sys.path:
    sys.path.insert(0, _here)

from service_support import client, live, long_doc, settings, shared_client  # noqa: E402,F401
