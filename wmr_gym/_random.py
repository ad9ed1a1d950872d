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

from wmr_gym._jit import jit

__all__ = ["uniforms"]

_NEXT_DOUBLE = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_void_p)(
    ctypes.cast(np.random.PCG64().ctypes.next_double, ctypes.c_void_p).value)


@jit
def _draw(next_double, states, out):  # pragma: no cover - compiled
    for b in range(states.size):
        for j in range(out.shape[1]):
            out[b, j] = next_double(states[b])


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
    out = np.empty((len(rngs), n))
    if not all(type(rng.bit_generator) is np.random.PCG64 for rng in rngs):
        for b, rng in enumerate(rngs):
            out[b] = rng.random(n)
        return out
    states = np.array([rng.bit_generator.ctypes.state_address for rng in rngs], dtype=np.uint64)
    _draw(_NEXT_DOUBLE, states, out)
    return out
