"""The compiled kernels against the same functions run as Python (``NUMBA_DISABLE_JIT=1``).

Where the two disagree, the compiled code is wrong: the Python is the
specification. Undefined arithmetic (a signed multiply that wraps) once
made a shape's key differ inside h_GD, so the alternative stop went unseen
on some processors and not on others. tests/differential.py says what is
compared; the Python side runs in one child process for the whole module.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from differential import observe
from procs import owned
from hypothesis import given, settings
from hypothesis import strategies as st

HERE = Path(__file__).resolve().parent


class PythonSide:
    """A child process that runs :func:`differential.observe` as plain Python."""

    def __init__(self) -> None:
        env = dict(os.environ, NUMBA_DISABLE_JIT="1", PYTHONPATH=os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))
        self.proc = subprocess.Popen(
            [sys.executable, str(HERE / "differential.py")], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            text=True, env=env, start_new_session=True, preexec_fn=owned,
        )

    def observe(self, seed: int) -> dict:
        assert self.proc.stdin and self.proc.stdout
        self.proc.stdin.write(f"{seed}\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"the Python side ended (exit {self.proc.wait()})")
        return json.loads(line)

    def close(self) -> None:
        if self.proc.stdin:
            self.proc.stdin.close()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


@pytest.fixture(scope="module")
def python_side() -> Iterator[PythonSide]:
    side = PythonSide()
    yield side
    side.close()


def first_difference(a, b, path: str = "") -> str | None:
    """Where two observations first differ, as a path into them, or None."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in a.keys() | b.keys():
            d = first_difference(a.get(k), b.get(k), f"{path}.{k}")
            if d:
                return d
        return None
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            d = first_difference(x, y, f"{path}[{i}]")
            if d:
                return d
        return None
    return None if a == b else f"{path}: compiled {a!r}, Python {b!r}"


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31))
def test_compiled_kernels_answer_as_their_python_does(python_side: PythonSide, seed: int) -> None:
    compiled = json.loads(json.dumps(observe(seed)))
    assert first_difference(compiled, python_side.observe(seed)) is None

