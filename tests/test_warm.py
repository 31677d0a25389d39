"""The kernel warm-up: the built-in planners by default, a plugin's only when named."""

from __future__ import annotations

import importlib

from tiltcore import planners
from tiltcore.warm import warm


def test_warming_auto_leaves_plugin_planners_alone() -> None:
    # a plugin planner that ignores its deadline must not hang the warm-up
    # that `tilt solve` runs before its clock starts
    importlib.import_module("tilt_test_planners")
    assert "test-sleep" in planners.names()
    assert warm(["auto"]) >= 0
    assert warm() >= 0
