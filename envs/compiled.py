"""Compiled code: one numba decorator, and its on-disk cache kept honest across modules.

numba keys a cached function by the stamp (modification time and size) of its own source file
only. A kernel that calls functions of another module (the leg command kernel calls the
mechanism's equations, the observation calls the terrain's ground height) would keep running the
old, inlined copy of them after that module changed. :func:`drop_stale_cache` deletes a module's
cache files when one of the modules it calls is newer than they are; numba then recompiles.
It handles numba's default location (``__pycache__`` beside the source); with ``NUMBA_CACHE_DIR``
set, clear that folder after editing a kernel.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numba
from numba.core.typing.typeof import Purpose

_njit = numba.njit(cache=True, error_model="numpy")


def kernel(function):
    """The decorator of every compiled function of the package: numba's ``njit``, cached on disk,
    with numpy's error model. Under numba's default (Python's) model every division checks its
    divisor and may raise ZeroDivisionError, and the checks keep the loops from being optimised:
    the 165-point height scan took 12.5 µs a call, 2.6 µs with numpy's model
    (``tests/benchmarks/bench_scan.py``). A division by zero gives inf or nan instead, as in
    numpy; the kernels' callers validate their inputs before a call. The options live here, not
    in the kernel's file, so the kernel's cache is dropped when this file is newer (numba would
    keep a kernel compiled under the old ones)."""
    _drop_once(function.__code__.co_filename)
    return _njit(function)


def entry_point(function, *args):
    """The machine code of the kernel ``function`` for the types of ``args``, as a callable that
    skips numba's dispatch: a call of a kernel from Python first types each argument to pick its
    compiled version, about 1 µs of the motor update's 2 µs (its record array of motor
    parameters is typed the slow way), six times a control step. Only for a call site whose
    arguments keep these types from call to call (the same arrays, or arrays of the same dtype,
    dimensions and layout; scalars of the same kind): the entry point converts its arguments to
    the types it was compiled for without checking them. Compiles (or loads from the cache) as
    a first call would."""
    return function.compile(tuple(numba.typeof(a, Purpose.argument) for a in args))


@functools.lru_cache(maxsize=None)
def _drop_once(module_file: str) -> None:
    """:func:`drop_stale_cache` of a kernel's module against this file, once per module and process
    (a module holds up to nine kernels, and each check lists its cache folder: 0.1 ms)."""
    drop_stale_cache(module_file, __file__)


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
