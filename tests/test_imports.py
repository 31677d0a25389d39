"""Every module of the two packages imports, and none hides a broken import of our own."""

from __future__ import annotations

import ast
import importlib
import pkgutil
from pathlib import Path

import pytest

import app
import tiltcore

REPO = Path(__file__).resolve().parents[1]


def modules() -> list[str]:
    names = []
    for pkg in (tiltcore, app):
        names.append(pkg.__name__)
        names += [m.name for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + ".")]
    return sorted(names)


def test_the_packages_have_the_modules_of_the_layout():
    found = set(modules())
    for name in ("tiltcore.model", "tiltcore.sim", "tiltcore.formats", "tiltcore.result", "tiltcore.runs.process",
                 "tiltcore.runs.pool", "tiltcore.runs.cluster", "tiltcore.runs.worker", "tiltcore.bench.sweep",
                 "app.store", "app.jobs.dispatcher", "app.main"):
        assert name in found


@pytest.mark.parametrize("name", modules())
def test_every_module_imports(name: str) -> None:
    importlib.import_module(name)


def _guarded_own_imports(path: Path) -> list[int]:
    """Lines of imports of tiltcore or app (or relative ones) inside a try whose handler catches ImportError."""
    hits = []
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.Try):
            continue
        catches = [h for h in node.handlers if h.type is not None and "ImportError" in ast.unparse(h.type)]
        if not catches:
            continue
        for stmt in node.body:
            for sub in ast.walk(stmt):
                own = (isinstance(sub, ast.ImportFrom) and (sub.level > 0 or (sub.module or "").split(".")[0] in ("tiltcore", "app"))
                       or isinstance(sub, ast.Import) and any(a.name.split(".")[0] in ("tiltcore", "app") for a in sub.names))
                if own:
                    hits.append(sub.lineno)
    return hits


def test_no_import_of_our_own_modules_is_silenced():
    found = {str(p.relative_to(REPO)): lines for root in ("tiltcore", "app") for p in sorted((REPO / root).rglob("*.py"))
             if (lines := _guarded_own_imports(p))}
    assert found == {}
