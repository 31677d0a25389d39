"""Shared fixtures: where the shared instances and conformance traces live.

The shared folder is the sibling ``../shared`` of the repository root, found
from this file's location so the tests run from any working directory.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
REPO = TESTS.parent
SHARED = REPO.parent / "shared"
CONFORMANCE = SHARED / "conformance"
INSTANCES = SHARED / "instances"

if str(TESTS) not in sys.path:  # lets test modules import tests/naive.py
    sys.path.insert(0, str(TESTS))


def conformance_files() -> list[Path]:
    """Every recorded trace (``*.json`` in ../shared/conformance)."""
    return sorted(CONFORMANCE.glob("*.json"))


def instance_files() -> list[Path]:
    """Every instance file in ../shared/instances (manifests left out)."""
    return sorted(p for p in INSTANCES.rglob("*.json") if p.name != "manifest.json")


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    """Parametrize ``conformance_file`` and ``instance_file`` over the shared files."""
    for name, files in (("conformance_file", conformance_files), ("instance_file", instance_files)):
        if name in metafunc.fixturenames:
            paths = files()
            metafunc.parametrize(name, paths, ids=[str(p.relative_to(SHARED)) for p in paths])


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    if not SHARED.is_dir():
        pytest.skip(f"shared folder {SHARED} not present")
    return SHARED


@pytest.fixture
def trace(conformance_file: Path) -> dict:
    """One conformance trace: instance (reference format), moves, frames."""
    return json.loads(conformance_file.read_text())


@pytest.fixture(scope="session")
def example_path(shared_dir: Path) -> Path:
    """The example board shipped with the reference code."""
    return shared_dir / "instances" / "example.json"


@pytest.fixture(scope="session")
def seed_trace_path(shared_dir: Path) -> Path:
    """A small trace whose board has a fixed seed."""
    return shared_dir / "conformance" / "seed-only.json"
