"""Shared fixtures: where the instance sets and the conformance traces live.

Both are part of the repository (``bench/instances`` and
``tests/data/conformance``), found from this file's location so the tests run
from any working directory. A missing data file is an error, never a skip.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Iterator

import pytest

TESTS = Path(__file__).resolve().parent
REPO = TESTS.parent
CONFORMANCE = TESTS / "data" / "conformance"
INSTANCES = REPO / "bench" / "instances"

if str(TESTS) not in sys.path:  # lets test modules import tests/naive.py
    sys.path.insert(0, str(TESTS))


def _require(paths: list[Path], where: Path) -> list[Path]:
    """``paths``, or a loud error when the folder holds none: the data must be there."""
    if not paths:
        raise pytest.UsageError(f"no data files in {where}; the repository should carry them")
    return paths


def conformance_files() -> list[Path]:
    """Every recorded trace (``*.json`` in tests/data/conformance)."""
    return _require(sorted(CONFORMANCE.glob("*.json")), CONFORMANCE)


def instance_files() -> list[Path]:
    """Every instance file in bench/instances (manifests left out)."""
    return _require(sorted(p for p in INSTANCES.rglob("*.json") if p.name != "manifest.json"), INSTANCES)


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    """Parametrize ``conformance_file`` and ``instance_file`` over the data files."""
    for name, files in (("conformance_file", conformance_files), ("instance_file", instance_files)):
        if name in metafunc.fixturenames:
            paths = files()
            metafunc.parametrize(name, paths, ids=[str(p.relative_to(REPO)) for p in paths])


def _existing(path: Path) -> Path:
    """``path`` itself; fails the test (not skips it) when the file is missing."""
    assert path.exists(), f"{path} is missing from the repository"
    return path


@pytest.fixture(scope="session", autouse=True)
def shared_optima(tmp_path_factory: pytest.TempPathFactory) -> None:
    """The worker processes of a parallel run share the optima the brute force finds (tests/naive.py)
    in the run's temporary folder, which they all have below them."""
    import naive

    parallel = "PYTEST_XDIST_WORKER" in os.environ
    naive.share_optima(tmp_path_factory.getbasetemp().parent / "optima" if parallel else None)


@pytest.fixture(scope="session")
def cluster() -> Iterator[str]:
    """The address of a LocalCluster of two single-threaded worker processes on loopback, warmed
    by the run layer's preload hook; one for every module that needs it (each costs seconds of CPU)."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=":0", memory_limit=0, preload=["tiltcore.runs.worker"]) as c:
        yield c.scheduler_address


@pytest.fixture(scope="session")
def instances_dir() -> Path:
    """The instance sets: ``p1``, ``p2``, ``p3`` and ``example.json``."""
    return _existing(INSTANCES)


@pytest.fixture(scope="session")
def conformance_dir() -> Path:
    """The conformance traces recorded with the reference simulator."""
    return _existing(CONFORMANCE)


@pytest.fixture
def trace(conformance_file: Path) -> dict:
    """One conformance trace: instance (reference format), moves, frames."""
    return json.loads(conformance_file.read_text())


@pytest.fixture(scope="session")
def example_path() -> Path:
    """The example board shipped with the reference code."""
    return _existing(INSTANCES / "example.json")


@pytest.fixture(scope="session")
def seed_trace_path() -> Path:
    """A small trace whose board has a fixed seed."""
    return _existing(CONFORMANCE / "seed-only.json")
