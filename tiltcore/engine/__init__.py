"""The compiled search engine: numba kernels on compact integer arrays."""

from pathlib import Path

from .cache import drop_stale_kernels

drop_stale_kernels(Path(__file__).parent)
