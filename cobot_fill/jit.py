"""The one decorator every compiled (numba) function of the package goes through: :func:`njit`.

Why not ``numba.njit(cache=True)``: numba keys a function's on-disk cache by its *own* source file, but a
compiled callee from another module is compiled *into* its caller. After an edit of
:func:`cobot_fill.franka.limit_torque`, its caller ``cobot_fill.control.torque_demand._account`` kept
running the old code from ``control/__pycache__`` until that folder was deleted
(``tests/test_numba_cache.py`` shows it).

Here the cache is keyed by the sources: the stamp in every index (``__pycache__/*.nbi``) is one SHA-256 of
the contents of *all* the package's files that hold compiled functions (the files that import this module,
and this module), so a change to any of them recompiles every kernel on the next run; an edit elsewhere in
the package keeps the cache. Contents, not mtimes: mtimes lie across git checkouts and copies. The options
weighed (``docs/performance.md``, "Compiled kernels"):

- no cache: every fresh process (pytest-xdist and Ray workers, the CLI's subprocesses) would compile
  again: 2.3-2.7 s for the first controller tick (0.2 s from the cache), 3-5 s for all 19 kernels of a run;
- a cache folder named by that hash: correct too, but every edit leaves a folder of stale code behind;
- numba's own cache with a locator whose source stamp is that hash (chosen): the normal ``__pycache__``
  next to each module, stale entries overwritten in place; ``NUMBA_CACHE_DIR`` is honoured, and where the
  package's folder is not writable (an installed wheel) it falls back to the user's cache folder, keyed by
  the same hash. If nothing is writable the kernels compile in each process, with a warning, no error.

The locator is set on this package's dispatchers only; other users of numba in the process keep numba's
own. Rule for kernels: the module-level constants a kernel reads (numba freezes them into the code) come
from modules that hold kernels, or are passed as arguments; ``tests/test_numba_cache.py`` checks it.
"""

from __future__ import annotations

import functools
import hashlib
import re
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numba
from numba.core import caching
from numba.core.dispatcher import Dispatcher
from numba.core.errors import NumbaWarning

_PACKAGE_DIR = Path(__file__).resolve().parent
#: How a module that holds compiled functions is told apart: it imports this one.
_USES_JIT = re.compile(
    r"^\s*(from\s+cobot_fill\.jit\s+import|import\s+cobot_fill\.jit\b|from\s+cobot_fill\s+import\s+jit\b)",
    re.MULTILINE)

F = TypeVar("F", bound=Callable[..., Any])


def kernel_sources() -> tuple[Path, ...]:
    """The package's files that hold compiled functions (they import this module), and this module."""
    found = {Path(__file__).resolve()}
    for path in _PACKAGE_DIR.rglob("*.py"):
        if "__pycache__" not in path.parts and _USES_JIT.search(path.read_text(encoding="utf-8")):
            found.add(path.resolve())
    return tuple(sorted(found))


@functools.cache
def sources_stamp() -> str:
    """SHA-256 of the relative paths and contents of :func:`kernel_sources`: the stamp of every kernel's
    cache (computed once a process; a file edited while the process runs is seen by the next one)."""
    digest = hashlib.sha256()
    for path in kernel_sources():
        digest.update(path.relative_to(_PACKAGE_DIR).as_posix().encode() + b"\0")
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


def _numba_class(name: str) -> type:
    """A class of ``numba.core.caching`` under its current name or its older ``_``-prefixed one."""
    found = getattr(caching, name, None) or getattr(caching, f"_{name}", None)
    if found is None:
        raise ImportError(f"numba {numba.__version__} has no numba.core.caching.{name}")
    return found


class _SourcesStamp:
    """Locator mixin: the source stamp is the package's kernel sources' hash, not the function's own file's."""

    def get_source_stamp(self) -> str:
        return sources_stamp()


class _UserProvidedLocator(_SourcesStamp, _numba_class("UserProvidedCacheLocator")):
    """``NUMBA_CACHE_DIR``, when it is set."""


class _InTreeLocator(_SourcesStamp, _numba_class("InTreeCacheLocator")):
    """The ``__pycache__`` next to the module, when it is writable."""


class _UserWideLocator(_SourcesStamp, _numba_class("UserWideCacheLocator")):
    """The user's cache folder (e.g. ``~/.cache/numba``), for a package installed where it cannot write."""


class _CacheImpl(caching.CompileResultCacheImpl):
    _locator_classes = [_UserProvidedLocator, _InTreeLocator, _UserWideLocator]


class _SourcesKeyedCache(caching.FunctionCache):
    """numba's function cache with the locators above; a cache it cannot write is a warning, not an error."""

    _impl_class = _CacheImpl

    def save_overload(self, sig, data) -> None:
        try:
            super().save_overload(sig, data)
        except OSError as error:
            warnings.warn(f"cobot_fill.jit: compiled code not cached ({error})", NumbaWarning, stacklevel=2)


def njit(func: F) -> F:
    """``numba.njit(nogil=True)`` with the cache keyed by the package's kernel sources (module docstring).

    Where no cache folder is writable, the function is compiled in each process and a warning says so."""
    dispatcher = numba.njit(nogil=True)(func)
    if not isinstance(dispatcher, Dispatcher):  # NUMBA_DISABLE_JIT: the Python function
        return dispatcher
    try:
        dispatcher._cache = _SourcesKeyedCache(dispatcher.py_func)  # what Dispatcher.enable_caching() does
    except RuntimeError:  # "cannot cache function ...: no locator available": no writable cache folder
        _warn_uncached(func.__code__.co_filename)  # and the dispatcher keeps numba's NullCache
    return dispatcher


_warned_uncached = False


def _warn_uncached(path: str) -> None:
    """Say once a process that the kernels are not cached (naming the first file that could not be)."""
    global _warned_uncached
    if not _warned_uncached:
        _warned_uncached = True
        warnings.warn(f"cobot_fill.jit: no writable cache folder (NUMBA_CACHE_DIR, next to {path}, the user's "
                      "cache): the package's kernels are compiled in each process", NumbaWarning, stacklevel=3)


__all__ = ["kernel_sources", "njit", "sources_stamp"]
