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


#: The longest a module may grow: past it, a module holds more than one concern.
MAX_LINES = 600


def _module_files() -> dict[str, Path]:
    out = {}
    for root in ("tiltcore", "app"):
        for p in sorted((REPO / root).rglob("*.py")):
            parts = list(p.relative_to(REPO).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = p
    return out


def _imports_of(name: str, path: Path, known: dict[str, Path]) -> set[str]:
    """Our own modules that module ``name`` imports, at the top or inside a function."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")
                up = up[: len(up) - (node.level - 1)]
                base = ".".join(up + ([base] if base else []))
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        else:
            continue
        found |= {t for t in targets if t in known and t != name}
    return found


def test_no_module_is_longer_than_one_concern_needs():
    long = {str(p.relative_to(REPO)): n for p in _module_files().values()
            if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert long == {}


def test_no_modules_import_each_other_in_a_circle():
    known = _module_files()
    graph = {name: _imports_of(name, path, known) for name, path in known.items()}
    cycles, state = [], {}

    def visit(node: str, trail: list[str]) -> None:
        state[node] = "open"
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                cycles.append(trail[trail.index(nxt):] + [nxt] if nxt in trail else [node, nxt])
            elif nxt not in state:
                visit(nxt, trail + [nxt])
        state[node] = "done"

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])
    assert cycles == []


def test_the_command_line_reaches_the_service_through_its_entry_points_alone():
    known = _module_files()
    reach = {name: sorted(t for t in _imports_of(name, path, known) if t.split(".")[0] == "app")
             for name, path in known.items() if name.startswith("tiltcore")}
    assert {k: v for k, v in reach.items() if v} == {"tiltcore.cli": ["app.client", "app.main"]}
