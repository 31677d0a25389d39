"""The kernel cache goes when any source of the engine changes (numba checks only a kernel's own module)."""

from __future__ import annotations

from pathlib import Path

from tiltcore.engine.cache import STAMP, drop_stale_kernels


def test_cached_kernels_go_when_a_source_changes_and_stay_otherwise(tmp_path: Path) -> None:
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "b.py").write_text("y = 2\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    (cache / "a.f-1.py311.nbi").write_bytes(b"old")
    (cache / "b.g-2.py311.1.nbc").write_bytes(b"old")
    (cache / "a.cpython-311.pyc").write_bytes(b"bytecode")
    assert drop_stale_kernels(tmp_path)  # no stamp yet: nothing vouches for the kernels
    assert sorted(p.name for p in cache.iterdir()) == sorted([STAMP, "a.cpython-311.pyc"])
    (cache / "b.g-2.py311.1.nbc").write_bytes(b"new")
    assert not drop_stale_kernels(tmp_path)
    assert (cache / "b.g-2.py311.1.nbc").exists()
    (tmp_path / "a.py").write_text("x = 3\n")  # another module than the kernel's own
    assert drop_stale_kernels(tmp_path)
    assert not (cache / "b.g-2.py311.1.nbc").exists()


def test_a_folder_it_cannot_write_is_left_alone(tmp_path: Path) -> None:
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "__pycache__").write_text("a file where the cache folder would be")
    assert not drop_stale_kernels(tmp_path)
