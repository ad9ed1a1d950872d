"""Compilation settings shared by every numba kernel of the package.

All hot-path math is written once as small scalar functions compiled with
:func:`jit`; the public broadcasting functions and the fused environment kernel
call those same functions, so the single env, the vector env and the public
API share one implementation.
"""

from __future__ import annotations

import functools

from numba import guvectorize, njit

__all__ = ["jit", "parallel_jit", "gufunc", "batched", "PARALLEL_MIN_ROWS"]

#: Batches of at least this many rows run the multi-threaded build.
PARALLEL_MIN_ROWS = 512

#: ``numba.njit`` with on-disk caching (first import compiles, later ones load).
jit = functools.partial(njit, cache=True, nogil=True)

#: The same, multi-threaded over ``numba.prange`` loops (used for large batches;
#: the serial build of the same source serves small ones).
parallel_jit = functools.partial(njit, cache=True, nogil=True, parallel=True)


def gufunc(signatures: list[str], layout: str):
    """Return a cached ``numba.guvectorize`` decorator (broadcasts leading axes)."""
    return guvectorize(signatures, layout, cache=True, nopython=True)


class batched:  # noqa: N801 - used as a decorator
    """Compile ``fn`` twice, serial and multi-threaded, from one source.

    ``fn``'s loop over rows uses ``numba.prange``; calling the result with
    ``(n_rows, *args)`` picks the multi-threaded build for large batches and
    the serial one (no thread start-up) for small ones.
    """

    def __init__(self, fn):
        self.serial = jit(fn)
        self.parallel = parallel_jit(fn)
        self.__doc__ = fn.__doc__
        self.__name__ = fn.__name__

    def __call__(self, n_rows: int, *args):
        build = self.parallel if n_rows >= PARALLEL_MIN_ROWS else self.serial
        return build(*args)
