"""Optional compilation of the numerical kernels.

The kernels are plain Python written in the subset numba compiles. With numba
installed they run compiled (cached on disk, so a process pays the compile once per
install); with ``RIG_CORE_NO_JIT=1`` or without numba the very same functions run as
Python, which is slow but handy for debugging and coverage.
"""

import os

JIT_DISABLED_BY_ENV = os.environ.get("RIG_CORE_NO_JIT", "") not in ("", "0")

try:
    if JIT_DISABLED_BY_ENV:
        raise ImportError("disabled by RIG_CORE_NO_JIT")
    import numba as _numba
except ImportError:  # pragma: no cover - exercised only without numba
    _numba = None

JIT_ENABLED = _numba is not None


def njit(function):
    """Compile ``function`` with numba (nopython, cached) when available."""
    if _numba is None:
        return function
    return _numba.njit(cache=True, nogil=True)(function)
