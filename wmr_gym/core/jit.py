"""Compilation settings shared by every numba kernel of the package.

All hot-path math is written once as small scalar functions compiled with
:func:`jit`; the public broadcasting functions and the fused environment kernel
call those same functions, so the single env, the vector env and the public
API share one implementation.
"""

from __future__ import annotations

import functools
import hashlib
import os
import sys
import types

from numba import guvectorize, njit

__all__ = ["jit", "lane_jit", "parallel_jit", "gufunc", "batched", "borrowing_jit", "fresh_jit",
           "rebind_globals", "call_tree_files", "tree_cached_jit", "PARALLEL_MIN_ROWS",
           "TABLE_PARALLEL_ROWS"]

# The numba releases this module's private uses (``_nrt``, the disk cache's names)
# were tested with are pinned in pyproject.toml; tests/test_jit.py fails loudly
# when numba changes them.

#: Batches of at least this many rows run the multi-threaded build.
PARALLEL_MIN_ROWS = 512

#: The same for reference tables (hundreds of samples per row: worth threads early).
TABLE_PARALLEL_ROWS = 4

#: ``numba.njit`` with on-disk caching (first import compiles, later ones load).
jit = functools.partial(njit, cache=True, nogil=True)

#: The same, multi-threaded over ``numba.prange`` loops (used for large batches;
#: the serial build of the same source serves small ones).
parallel_jit = functools.partial(njit, cache=True, nogil=True, parallel=True)


#: ``jit`` for the scalar helpers that the step kernel's vectorized loops call (and for
#: the kernel's own builds): numba's default (Python) error model tests each float
#: division for a zero divisor and raises, a branch that keeps a loop scalar; numpy's
#: gives inf or nan instead. Only for code whose divisors are nonzero wherever a
#: quotient is used (the results are then the same, bit for bit).
lane_jit = functools.partial(jit, error_model="numpy")


#: ``jit`` without the disk cache, for code that calls compiled helpers of other
#: modules outside a kernel build (:func:`rebind_globals`): numba's cache checks only
#: the file of the function it compiles, so a cached caller would keep an edited
#: callee's old machine code. It compiles once per process instead.
fresh_jit = functools.partial(njit, cache=False, nogil=True)


#: ``jit`` for kernels and their helpers that never allocate and only index the
#: arrays they are given (the caller owns them). Without numba's reference
#: counting, which otherwise adds atomic increments and decrements around the
#: array arguments that a helper uses on some branches only, once per row.
borrowing_jit = functools.partial(jit, _nrt=False)


def _twin(fn, name_suffix: str, globals_: dict | None = None) -> types.FunctionType:
    """A copy of ``fn`` named ``fn.__qualname__ + name_suffix``, with ``globals_``.

    numba's on-disk cache is keyed by the function's qualified name and line
    (not by its compile options or globals): a build that differs in either
    needs a name of its own, or it would load another build's machine code.
    """
    twin = types.FunctionType(fn.__code__, fn.__globals__ if globals_ is None else globals_,
                              fn.__name__ + name_suffix, fn.__defaults__, fn.__closure__)
    twin.__qualname__ = fn.__qualname__ + name_suffix
    twin.__module__ = fn.__module__
    twin.__doc__ = fn.__doc__
    return twin


def _label(key: str, value: object) -> str:
    """What identifies a bound global in a build's cache name: a function by its
    module, name and the text of its module's file (numba's cache checks only the
    file of the function it compiles, so an edit of an inlined helper elsewhere
    must change the name); any other value by its ``repr``."""
    target = getattr(value, "py_func", value)
    if not callable(target):
        return f"{key}={value!r}"
    module = sys.modules.get(getattr(target, "__module__", ""), None)
    source = getattr(module, "__file__", None)
    text = b""
    if source and os.path.isfile(source):
        with open(source, "rb") as fh:
            text = fh.read()
    return (f"{key}={getattr(target, '__module__', '')}.{getattr(target, '__qualname__', '')}:"
            f"{hashlib.sha1(text).hexdigest()}")


def rebind_globals(fn, **names):
    """A copy of the plain function ``fn`` whose global ``names`` are bound anew.

    numba freezes globals at compile time, so this is how one kernel source
    serves several compiled helpers (e.g. one reference family's stream
    emitter) and still caches each build under a name of its own. The name
    changes with the bound functions' source files and with any plain value
    bound (e.g. a digest of the array layout the build indexes), and with the
    text of every file of its call tree (:func:`call_tree_files`, with the new
    globals), so an edit never loads a stale build from the disk cache.
    """
    globals_ = {**fn.__globals__, **names}
    labels = [_label(key, value) for key, value in sorted(names.items())]
    # the helpers of the helpers, bound or imported, in whichever file they live
    labels.append(_tree_digest(types.FunctionType(fn.__code__, globals_, fn.__name__,
                                                   fn.__defaults__, fn.__closure__)))
    # a short digest keeps the cache's file names short when rebound functions nest
    digest = hashlib.sha1(";".join(labels).encode()).hexdigest()[:12]
    return _twin(fn, f"__{digest}", globals_)


def _names(code: types.CodeType) -> set[str]:
    """The global names ``code`` and the code nested in it use."""
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _names(const)
    return names


def call_tree_files(fn) -> list[str]:
    """The source files of ``fn`` (a plain function or a numba dispatcher) and of every
    compiled function it calls, transitively: the dispatchers its code names as
    globals (``from module import helper``; a call through a module attribute is not
    followed)."""
    seen: set[int] = set()
    files: set[str] = set()
    stack = [getattr(fn, "py_func", fn)]
    while stack:
        target = stack.pop()
        if id(target) in seen:
            continue
        seen.add(id(target))
        files.add(target.__code__.co_filename)
        for name in _names(target.__code__):
            callee = getattr(target.__globals__.get(name), "py_func", None)
            if callee is not None:
                stack.append(callee)
    return sorted(files)


def _tree_digest(fn) -> str:
    """SHA-1 of the text of every file of ``fn``'s call tree (:func:`call_tree_files`;
    a file that cannot be read counts by its name)."""
    digest = hashlib.sha1()
    for path in call_tree_files(fn):
        digest.update(path.encode())
        if os.path.isfile(path):
            with open(path, "rb") as fh:
                digest.update(fh.read())
    return digest.hexdigest()


def tree_cached_jit(fn, **options):
    """``jit(fn)`` with the disk cache, for a function that calls compiled helpers of
    other modules (which :data:`fresh_jit` would compile in every process): built
    through :func:`rebind_globals`, whose name covers the text of every file of the
    call tree, so an edit of any helper it calls compiles it anew instead of loading
    stale machine code (numba's cache checks only the caller's file)."""
    return jit(rebind_globals(fn), **options)


def gufunc(signatures: list[str], layout: str):
    """Return a cached ``numba.guvectorize`` decorator (broadcasts leading axes)."""
    return guvectorize(signatures, layout, cache=True, nopython=True)


class batched:  # noqa: N801 - used as a decorator
    """Compile ``fn`` twice, serial and multi-threaded, from one source.

    ``fn``'s loop over rows uses ``numba.prange``; calling the result with
    ``(n_rows, *args)`` picks the multi-threaded build for batches of at least
    ``min_rows`` rows and the serial one (no thread start-up) for smaller ones.
    Use ``@batched`` (``min_rows=PARALLEL_MIN_ROWS``, for cheap rows) or
    ``@batched.at_least(n)`` for rows that are expensive on their own.
    """

    def __init__(self, fn, min_rows: int = PARALLEL_MIN_ROWS, **options):
        self.min_rows = min_rows
        self.serial = jit(fn, **options)
        # the cache does not tell the parallel build from the serial one (see _twin)
        self.parallel = parallel_jit(_twin(fn, "_parallel"), **options)
        self.__doc__ = fn.__doc__
        self.__name__ = fn.__name__

    @classmethod
    def at_least(cls, min_rows: int):
        """Decorator: the multi-threaded build from ``min_rows`` rows."""
        return functools.partial(cls, min_rows=min_rows)

    @classmethod
    def borrowing(cls, fn):
        """Decorator for kernels that only index the arrays they are given (see
        :data:`borrowing_jit`)."""
        return cls(fn, _nrt=False)

    def __call__(self, n_rows: int, *args):
        build = self.parallel if n_rows >= self.min_rows else self.serial
        return build(*args)
