"""Planners that misbehave on purpose, loaded as a plugin (TILT_PLANNER_MODULES).

They let the tests pin down what the runner does with a planner that ignores
its deadline and stop flag, one that crashes its process, one that eats
memory, and one that needs a seed.
"""

from __future__ import annotations

import os
import time

from tiltcore.model import Instance
from tiltcore.planners.base import Limits, Result, register


@register("test-sleep", "ignores its deadline and its stop flag")
def sleep_forever(instance: Instance, limits: Limits, options: dict) -> Result:
    while True:
        time.sleep(0.05)
        limits.report(0, 0, None, phase="sleeping")


@register("test-crash", "kills its own process")
def crash(instance: Instance, limits: Limits, options: dict) -> Result:
    os.abort()


@register("test-hog", "allocates memory until none is left")
def hog(instance: Instance, limits: Limits, options: dict) -> Result:
    keep = []
    while True:
        keep.append(bytearray(32 * 2**20))


@register("test-seed", "needs a fixed seed tile", needs_seed=True)
def seeded(instance: Instance, limits: Limits, options: dict) -> Result:
    return Result("infeasible")
