"""Uniform draws from many numpy generators at once, for resets of many rows.

A reset of ``m`` rows takes ``rng.random(n)`` from each row's own generator
(that is what makes row ``i`` of the vector env follow a single env seeded
alike). One Python call per generator costs about a microsecond, more than the
rest of a row's reset: for the PCG64 generators that Gymnasium's seeding makes,
:func:`uniforms` instead calls the bit generator's ``next_double`` (numpy's own
C function, reached through its ``ctypes`` interface) from compiled code. That
is the function ``Generator.random`` calls for each double, so the numbers
and the generators' states after the draw are the same, bit for bit.
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from wmr_gym.core.jit import borrowing_jit

__all__ = ["uniforms", "GeneratorBank", "NEXT_DOUBLE", "draw_rows"]

#: numpy's PCG64 ``next_double`` (a ctypes function of a bit generator's state
#: address), for compiled code: pass it as an argument (a global would keep the
#: function out of numba's disk cache).
NEXT_DOUBLE = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_void_p)(
    ctypes.cast(np.random.PCG64().ctypes.next_double, ctypes.c_void_p).value)


#: Below this many generators the Python calls cost less than reaching the C function.
_FEW = 4

_NO_TAIL = np.empty((0, 0))  # draw_rows' tail when all of a row's draws go to its head


@borrowing_jit
def draw_rows(next_double, addresses, rows, head, tail):  # pragma: no cover - compiled
    """For each ``rows[b]``, what ``rng.random(head.shape[1] + tail.shape[1])`` of
    the PCG64 bit generator at ``addresses[rows[b]]`` would draw, split into
    ``head[b]`` and ``tail[b]`` (``next_double`` is :data:`NEXT_DOUBLE`; a
    ``tail`` of no columns may have no rows either)."""
    for b in range(rows.size):
        state = addresses[rows[b]]
        for j in range(head.shape[1]):
            head[b, j] = next_double(state)
        for j in range(tail.shape[1]):
            tail[b, j] = next_double(state)


def _states(rngs: Sequence[np.random.Generator]) -> NDArray[np.uint64] | None:
    """State addresses of the generators' PCG64 bit generators (``None`` unless all are)."""
    if not all(type(rng.bit_generator) is np.random.PCG64 for rng in rngs):
        return None
    return np.array([rng.bit_generator.ctypes.state_address for rng in rngs], dtype=np.uint64)


def _draw_states(states: NDArray[np.uint64], n: int) -> NDArray[np.float64]:
    """``n`` uniforms from each PCG64 bit generator at the addresses ``states``."""
    out = np.empty((states.size, n))
    draw_rows(NEXT_DOUBLE, states, np.arange(states.size), out, _NO_TAIL)
    return out


def _random_each(rngs: Sequence[np.random.Generator], n: int) -> NDArray[np.float64]:
    """The fallback: one ``rng.random(n)`` per generator."""
    out = np.empty((len(rngs), n))
    for b, rng in enumerate(rngs):
        out[b] = rng.random(n)
    return out


def uniforms(rngs: Sequence[np.random.Generator], n: int) -> NDArray[np.float64]:
    """``np.stack([rng.random(n) for rng in rngs])``, without a Python call per generator
    when they all run on PCG64 (otherwise exactly that).

    Like ``Generator.random`` without its lock: not for generators that other
    threads draw from at the same time.

    Returns
    -------
    ndarray, shape (len(rngs), n)
        Uniforms in [0, 1).
    """
    if len(rngs) < _FEW:
        return _random_each(rngs, n)
    states = _states(rngs)
    return _random_each(rngs, n) if states is None else _draw_states(states, n)


class GeneratorBank:
    """One generator per row, drawn from by row index (for the vector env's resets).

    It keeps the generators' state addresses, so that :meth:`uniforms` for any
    set of rows makes no Python call per row. Pickling and copying keep the
    generators and find the addresses anew.

    Parameters
    ----------
    generators : sequence of numpy.random.Generator
        Generator of row ``i`` at position ``i``.
    """

    def __init__(self, generators: Sequence[np.random.Generator]) -> None:
        self.generators = tuple(generators)
        self._addresses = _states(self.generators)

    def __len__(self) -> int:
        return len(self.generators)

    @property
    def addresses(self) -> NDArray[np.uint64] | None:
        """The state address of each row's PCG64 bit generator (for
        :func:`draw_rows`); ``None`` unless every generator runs on PCG64."""
        return self._addresses

    def uniforms(self, rows: NDArray[np.int64], n: int) -> NDArray[np.float64]:
        """``uniforms([generators[i] for i in rows], n)``, shape ``(len(rows), n)``."""
        rows = np.asarray(rows, dtype=np.int64)
        if self._addresses is None:
            return _random_each([self.generators[i] for i in rows.tolist()], n)
        return _draw_states(self._addresses[rows], n)

    def __getstate__(self) -> dict[str, object]:
        return {"generators": self.generators}

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__init__(state["generators"])  # type: ignore[misc, arg-type]
