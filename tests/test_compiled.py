"""numba's on-disk cache: a kernel's cache files go when a module it calls changes."""

from __future__ import annotations

import os

from wheelleg.envs.compiled import drop_stale_cache


def test_cache_files_older_than_a_dependency_are_dropped(tmp_path):
    kernel, dependency = tmp_path / "kernel.py", tmp_path / "equations.py"
    kernel.write_text("")
    dependency.write_text("")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    old, fresh, other = cache / "kernel.step-10.py311.nbi", cache / "kernel.step-10.py311.1.nbc", cache / "other.f-1.py311.nbi"
    for f in (old, fresh, other):
        f.write_text("")
    os.utime(old, (1000, 1000))
    os.utime(other, (1000, 1000))
    os.utime(dependency, (2000, 2000))
    os.utime(fresh, (3000, 3000))
    drop_stale_cache(str(kernel), str(dependency))
    assert not old.exists()  # older than the changed dependency: numba would run the stale copy
    assert fresh.exists()  # written after it
    assert other.exists()  # another module's cache is not touched


def test_kernels_divide_by_zero_as_numpy_does():
    """The package's decorator compiles under numpy's error model (numba's default, Python's,
    raises ZeroDivisionError, and its divisor checks cost the height scan 5x)."""
    import math

    import numba

    from wheelleg.envs.compiled import kernel

    def ratio(a, b):
        return a / b

    assert kernel(ratio)(1.0, 0.0) == math.inf and math.isnan(kernel(ratio)(0.0, 0.0))
    try:
        numba.njit(ratio)(1.0, 0.0)
    except ZeroDivisionError:
        pass
    else:
        raise AssertionError("numba's default error model should raise here")
