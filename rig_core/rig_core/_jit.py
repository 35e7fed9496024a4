"""Optional compilation of the numerical kernels.

The kernels are plain Python written in the subset numba compiles. With numba
installed they run compiled (cached on disk, so a process pays the compile once per
install); with ``RIG_CORE_NO_JIT=1`` or without numba the very same functions run as
Python, which is slow but handy for debugging and coverage.
"""

import hashlib
import os
from pathlib import Path


def _source_digest():
    """A hash of every source of this package (its numba cache's folder; and what a
    study's Dask workers must share with the client, rig_core.study.engine)."""
    sources = sorted(Path(__file__).resolve().parent.rglob("*.py"))
    return hashlib.sha256(b"".join(p.read_bytes() for p in sources)).hexdigest()[:16]


SOURCE_DIGEST = _source_digest()


def _cache_dir():
    """numba's on-disk cache checks only the source file of each compiled function, not
    those of the kernels it calls (a kernel of plant.py inlined into simulate.py's
    loop stays stale after plant.py changes). So the cache lives in a folder named
    after a hash of every source of this package: any change starts a fresh one."""
    digest = SOURCE_DIGEST
    base = os.environ.get("RIG_CORE_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "rig_core", "numba")
    return os.path.join(base, digest)


os.environ["NUMBA_CACHE_DIR"] = _cache_dir()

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


def direct(kernel, *args):
    """``kernel`` compiled for the types of ``args`` (an example call, so they must be
    throwaway: a kernel may update its arrays in place), as a function that skips
    numba's dispatch. The dispatcher types every argument at each call, a fingerprint
    of each nested tuple, which cost more than the kernel itself in the nodes' calls
    once per sample (control_step 9 us, 3.6 us direct; plant_step 3.1, 1.7). The very
    same machine code runs; the caller must pass arguments of those same types.
    Without numba: the function itself."""
    if _numba is None or not isinstance(kernel, _numba.core.dispatcher.Dispatcher):
        return kernel
    kernel(*args)
    overload = kernel.overloads.get(tuple(kernel.typeof_pyval(a) for a in args))
    return kernel if overload is None else overload.entry_point
