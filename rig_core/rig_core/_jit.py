"""Optional compilation of the numerical kernels.

The kernels are plain Python written in the subset numba compiles. With numba
installed they run compiled (cached on disk, so a process pays the compile once per
install); with ``RIG_CORE_NO_JIT=1`` or without numba the very same functions run as
Python, which is slow but handy for debugging and coverage.
"""

import functools
import hashlib
import os
import sys
import threading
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

# numba is imported at the first use of a kernel, not with the modules that declare
# them: a process that only validates parameters or checks a run (rigctl params,
# rigctl run-check, rig_monitor) never pays its ~0.25 s import.
_numba = None
_loaded = False
_waiting = []  # kernels declared before numba was loaded
_loading = threading.RLock()  # (a node's service thread may be the first to use one)


def _load_numba():
    """Import numba (once) and turn every kernel declared so far into a numba
    dispatcher, also where modules hold it by name: numba finds a kernel's callees in
    its module's globals when it compiles, and they must be dispatchers by then."""
    with _loading:
        return _numba if _loaded else _load_numba_now()


def _load_numba_now():
    global _numba, _loaded
    if not JIT_DISABLED_BY_ENV:
        try:
            import numba
            _numba = numba
        except ImportError:  # pragma: no cover - exercised only without numba
            _numba = None
    for kernel in _waiting:
        kernel.compiled = kernel.py_func if _numba is None else _compile(kernel.py_func)
    # every module holding a kernel by name (its own, and those that imported it)
    for module in list(sys.modules.values()):
        names = getattr(module, "__dict__", None)
        if not isinstance(names, dict):
            continue
        for name, value in list(names.items()):
            if type(value) is Kernel:
                names[name] = value.compiled
    _waiting.clear()
    _loaded = True
    return _numba


def _compile(function):
    return _numba.njit(cache=True, nogil=True)(function)


class Kernel:
    """A kernel whose module was imported before numba was: the first call (or a
    look at what numba knows of it) loads numba and compiles every kernel."""

    def __init__(self, function):
        functools.update_wrapper(self, function)
        self.py_func = function
        self.compiled = None
        _waiting.append(self)

    def __call__(self, *args, **kwargs):
        return compiled(self)(*args, **kwargs)

    def __getattr__(self, name):  # (the dispatcher's own: overloads, typeof_pyval, ...)
        if name in ("py_func", "compiled") or name.startswith("__"):
            raise AttributeError(name)
        return getattr(compiled(self), name)


def compiled(kernel):
    """The kernel as it runs: numba's dispatcher (or, without numba, the function)."""
    if type(kernel) is Kernel:
        if kernel.compiled is None:
            _load_numba()
        return kernel.compiled
    return kernel


def njit(function):
    """Compile ``function`` with numba (nopython, cached) when available: at once if
    numba is loaded, else at the first use of any kernel."""
    if _loaded:
        return function if _numba is None else _compile(function)
    return Kernel(function)


def direct(kernel, *args):
    """``kernel`` compiled for the types of ``args`` (an example call, so they must be
    throwaway: a kernel may update its arrays in place), as a function that skips
    numba's dispatch. The dispatcher types every argument at each call, a fingerprint
    of each nested tuple, which cost more than the kernel itself in the nodes' calls
    once per sample (control_step 9 us, 3.6 us direct; plant_step 3.1, 1.7). The very
    same machine code runs; the caller must pass arguments of those same types.
    Without numba: the function itself."""
    kernel = compiled(kernel)  # (numba is loaded now if the kernel is one of ours)
    if _numba is None or not isinstance(kernel, _numba.core.dispatcher.Dispatcher):
        return kernel
    kernel(*args)
    overload = kernel.overloads.get(tuple(kernel.typeof_pyval(a) for a in args))
    return kernel if overload is None else overload.entry_point
