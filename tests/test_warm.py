"""The kernel warm-up: the built-in planners by default, a plugin's only when named."""

from __future__ import annotations

import importlib

import pytest

import tiltcore.warm
from tiltcore import planners
from tiltcore.warm import warm


def test_warming_auto_leaves_plugin_planners_alone() -> None:
    # a plugin planner that ignores its deadline must not hang the warm-up
    # that `tilt solve` runs before its clock starts
    importlib.import_module("tilt_test_planners")
    assert "test-sleep" in planners.names()
    assert warm(["auto"]) >= 0
    assert warm() >= 0


def test_warming_says_how_far_it_is_once_it_takes_long(monkeypatch) -> None:
    from tiltcore import warm as warm_module

    lines, seen = [], []
    assert warm(["bfs", "ggd"], say=lines.append, progress=lambda k, n, name: seen.append((k, n, name))) >= 0
    assert seen == [(1, 2, "bfs"), (2, 2, "ggd")] and lines == []  # cached kernels load at once: nothing to say
    monkeypatch.setattr(warm_module, "SLOW", 0.0)  # as if every planner took long to compile
    warm(["bfs", "ggd"], say=lines.append)
    assert lines[0].startswith("compiling kernels for 2 planner(s)")
    assert [line.split(" (")[0] for line in lines[1:]] == ["compiling kernels: 1/2 planners ready",
                                                           "compiling kernels: 2/2 planners ready"]


def test_a_queued_job_waits_in_phase_compiling_while_the_kernels_compile() -> None:
    from types import SimpleNamespace

    from app.api.jobs import _waiting

    def ctx(kernels: str) -> SimpleNamespace:
        return SimpleNamespace(executor=SimpleNamespace(stats=lambda: {"kernels": kernels}))

    assert _waiting({"status": "queued"}, ctx("compiling: 3 of 9 planners ready"))["phase"] == "compiling"
    assert _waiting({"status": "queued"}, ctx("ready")) is None
    assert _waiting({"status": "running"}, ctx("loading")) is None


def test_two_processes_warm_the_two_families_side_by_side(monkeypatch) -> None:
    monkeypatch.setattr(tiltcore.warm, "kernels_cached", lambda: False)  # as on a fresh install
    seen = []
    assert warm(["mmp", "bfs"], progress=lambda k, n, name: seen.append(name), processes=2) >= 0
    assert seen == ["bfs", "mmp"]  # this process warms its own family first, then loads what the helper compiled


def test_cached_kernels_are_loaded_in_one_process(monkeypatch) -> None:
    assert tiltcore.warm.kernels_cached()  # the suite runs after the warm-up
    monkeypatch.setattr(tiltcore.warm, "_fork_warm", lambda names: pytest.fail(f"a helper forked for {names}"))
    seen = []
    assert warm(["mmp", "bfs"], progress=lambda k, n, name: seen.append(name), processes=2) >= 0
    assert seen == ["mmp", "bfs"]
