"""numba's on-disk cache, kept honest across modules.

numba keys a cached function by the stamp (modification time and size) of its own source file
only. A kernel that calls functions of another module (the leg command kernel calls the
mechanism's equations, the observation calls the terrain's ground height) would keep running the
old, inlined copy of them after that module changed. :func:`drop_stale_cache` deletes a module's
cache files when one of the modules it calls is newer than they are; numba then recompiles.
It handles numba's default location (``__pycache__`` beside the source); with ``NUMBA_CACHE_DIR``
set, clear that folder after editing a kernel.
"""

from __future__ import annotations

from pathlib import Path


def drop_stale_cache(module_file: str, *dependencies: str) -> None:
    """Delete the numba cache files of ``module_file`` older than any of ``dependencies`` (source paths)."""
    src = Path(module_file)
    newest = max(Path(d).stat().st_mtime for d in dependencies)
    for f in (src.parent / "__pycache__").glob(f"{src.stem}.*.nb[ic]"):
        try:
            if f.stat().st_mtime < newest:
                f.unlink()
        except OSError:  # another process removed or rewrote it first
            pass
