"""numba kernels with hexarot's on-disk cache: the one place a calculation is compiled.

A per-step formula that costs more in numpy's call overhead than in arithmetic (a few dozen
operations on 3- to 24-vectors) is written once as a :func:`kernel`; numpy callers call it
too, so each formula has a single implementation. Kernels compile on first use and are
cached on disk: the first run on a machine pays ~2 s of compilation (announced on stderr by
:func:`announce_compilation`), later ones load the machine code. The cache lives in the
user's cache directory (``platformdirs.user_cache_dir("hexarot")/numba``, on Linux
``~/.cache/hexarot/numba``), never inside the installed package: a package directory may be
read-only, and numba's default (a ``__pycache__`` beside the source) left an empty namespace
package behind that shadowed an editable reinstall. When ``NUMBA_CACHE_DIR`` is set, numba's
own rule applies and the cache goes there. When no cache directory is writable the kernels
are compiled in every process instead.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from numba import njit
from numba.core.caching import CompileResultCacheImpl, FunctionCache, UserProvidedCacheLocator

__all__ = ["kernel", "cache_directory", "announce_compilation"]


def cache_directory() -> Path | None:
    """Where the compiled kernels are cached: ``$NUMBA_CACHE_DIR`` when set, else the user's
    cache directory for hexarot (``~/.cache/hexarot/numba`` on Linux). None when it cannot
    be written."""
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        return Path(env)
    import platformdirs

    return Path(platformdirs.user_cache_dir("hexarot", appauthor=False)) / "numba"


class _UserCacheLocator(UserProvidedCacheLocator):
    """numba's locator for a user-provided directory, pointed at :func:`cache_directory`
    without setting ``numba.config.CACHE_DIR`` (which would move every other numba user's
    cache in the process too)."""

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = str(cache_directory() / self.get_suitable_cache_subpath(py_file))

    @classmethod
    def from_function(cls, py_func, py_file):
        if cache_directory() is None:
            return None
        # (the mixin's from_function: None when the directory is not writable)
        return super(UserProvidedCacheLocator, cls).from_function(py_func, py_file)


class _UserCacheImpl(CompileResultCacheImpl):
    _locator_classes = [_UserCacheLocator]


class _UserCache(FunctionCache):
    _impl_class = _UserCacheImpl


_KERNELS: list = []


def kernel(func):
    """``njit`` with hexarot's on-disk cache (never numba's in-tree ``__pycache__``)."""
    disp = njit(func)
    try:
        disp._cache = _UserCache(disp.py_func)
    except RuntimeError:  # no writable cache directory: compile in each process
        pass
    _KERNELS.append(disp)
    return disp


_announced: set = set()  # the kernels already announced in this process
_said: list = []  # (non-empty once the message was printed in this process)


def _cached(disp) -> bool:
    cache_file = getattr(getattr(disp, "_cache", None), "_cache_file", None)
    index = getattr(cache_file, "_index_path", None)
    return index is not None and os.path.exists(index)


def announce_compilation(stream=None, kernels=None) -> bool:
    """Say once per process, before the pause, that ``kernels`` (default: every kernel) are
    about to be compiled (when some are neither compiled in this process nor in the on-disk
    cache); a caller names the kernels it is about to run. Returns whether it printed."""
    kernels = list(_KERNELS if kernels is None else kernels)
    fresh = [d for d in kernels if id(d) not in _announced]
    if not fresh:
        return False
    _announced.update(id(d) for d in kernels)
    todo = [d for d in fresh if not d.overloads and not _cached(d)]
    if not todo or _said:  # (said once per process: the later ones are part of the pause)
        return False
    _said.append(True)
    where = cache_directory()
    print(f"hexarot: compiling kernels, once, ~2 s (cached in {where})" if where else
          "hexarot: compiling kernels, ~2 s (no writable cache directory: every process "
          "compiles them)", file=stream or sys.stderr, flush=True)
    return True
