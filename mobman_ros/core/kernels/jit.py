"""How the kernels are compiled: ``numba.njit`` with numpy's error model, cached on disk.

numba is optional: without it :data:`AVAILABLE` is False and :func:`jit` returns the plain
Python function (correct, slow). Compiled code is cached (``cache=True``'s files: next to
the module, or in ``NUMBA_CACHE_DIR`` / a user cache directory where the package is
read-only). numba's own cache is fresh while the *defining* file is unchanged; a kernel
here inlines helpers and reads thresholds from other files, so the caches of these kernels
are stamped with the content of every file in :data:`SOURCES` instead: editing any of
them recompiles every kernel (about 10 s), never loads a stale one.
"""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path

try:  # pragma: no cover - which branch runs depends on the environment
    import numba
    from numba.core import caching

    AVAILABLE = True
except ImportError:  # pragma: no cover
    numba = None
    caching = None
    AVAILABLE = False

_CORE = Path(__file__).resolve().parents[1]
# Every file whose code or constants a kernel compiles in: this package, and the core modules
# it imports thresholds and inlined formulas from.
SOURCES = (
    *sorted((_CORE / "kernels").glob("*.py")),
    _CORE / "geometry.py",
    _CORE / "inverse_kinematics.py",
)


def sources_digest(paths=SOURCES) -> str:
    """SHA-256 over the names and contents of ``paths``: the kernels' cache stamp."""
    digest = hashlib.sha256()
    for path in paths:
        digest.update(Path(path).name.encode() + b"\0" + Path(path).read_bytes() + b"\0")
    return digest.hexdigest()


_stamp = lru_cache(maxsize=1)(sources_digest)


def _kernel_cache_class():
    """A numba FunctionCache whose file-backed locators use :func:`sources_digest`."""

    def stamped(locator):
        if not issubclass(locator, caching._SourceFileBackedLocatorMixin):
            return locator
        return type(f"Kernel{locator.__name__}", (locator,), {"get_source_stamp": _stamped})

    def _stamped(self) -> str:
        return _stamp()

    impl = type(
        "KernelCacheImpl",
        (caching.CompileResultCacheImpl,),
        {"_locator_classes": [stamped(c) for c in caching.CompileResultCacheImpl._locator_classes]},
    )
    return type("KernelFunctionCache", (caching.FunctionCache,), {"_impl_class": impl})


_CACHE = _kernel_cache_class() if AVAILABLE else None


def jit(function=None, *, inline: bool = False):
    """``numba.njit`` with numpy's floating-point error semantics (inf/nan, no exceptions),
    ``nogil`` and the kernels' cache.

    ``inline=True`` for the helpers called per via-point or sample: inlined at numba's
    level, a call costs nothing, whereas a real call passing :class:`Constants` costs about
    0.2 us in reference counting of its arrays (measured), more than the arithmetic of a
    via-point.
    """
    if function is None:
        return lambda f: jit(f, inline=inline)
    if numba is None:  # pragma: no cover
        return function
    options = {"inline": "always"} if inline else {}
    dispatcher = numba.njit(nogil=True, error_model="numpy", **options)(function)
    dispatcher._cache = _CACHE(dispatcher.py_func)
    return dispatcher
