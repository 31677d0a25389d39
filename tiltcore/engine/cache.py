"""Keep numba's on-disk kernel cache in step with the engine's sources.

numba caches each kernel beside its module and checks only that module's
own file, while a compiled kernel holds the code of every kernel it calls,
from other modules too. After a change to one module (an update, a pull)
the cached kernels of the others would still run the old code, so the
whole cache goes as soon as any source of the engine differs.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

#: The file in the cache folder naming the sources its kernels were built from.
STAMP = "engine-sources.sha256"


def drop_stale_kernels(folder: Path) -> bool:
    """Delete the cached kernels in ``folder/__pycache__`` unless they match the ``*.py`` in ``folder``.

    Returns True if it deleted them. A folder it may not write to (a
    read-only install, where numba caches elsewhere) is left alone.
    """
    digest = hashlib.sha256()
    for source in sorted(folder.glob("*.py")):
        digest.update(source.name.encode() + b"\0" + source.read_bytes())
    cache = folder / "__pycache__"
    stamp = cache / STAMP
    try:
        if stamp.read_text() == digest.hexdigest():
            return False
    except OSError:
        pass
    try:
        cache.mkdir(exist_ok=True)
        for kernel in [*cache.glob("*.nbi"), *cache.glob("*.nbc")]:
            kernel.unlink(missing_ok=True)
        stamp.write_text(digest.hexdigest())
    except OSError:
        return False
    return True
