"""Counter-based, approximately Gaussian noise (SplitMix64 + Irwin-Hall) for the kernel.

Each episode draws one 63-bit key from the env's ``np_random``; the noise of
step ``k`` and channel ``c`` is a pure function of ``(key, k, c)``. The single
env and every row of the vector env therefore see the same noise for the same
seed, whatever the batch size, and no generator is called per step.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wmr_gym.core.jit import jit

__all__ = ["gaussian", "normal_scalar", "NOISE_CHANNELS", "N_CHANNELS"]

#: Noise channels per step, by index: process noise on (v, omega), localization on
#: (x, y, theta).
NOISE_CHANNELS = ("v", "omega", "x", "y", "theta")
N_CHANNELS = len(NOISE_CHANNELS)

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31 = np.uint64(30), np.uint64(27), np.uint64(31)
_S16, _S32, _S48 = np.uint64(16), np.uint64(32), np.uint64(48)
_MASK16 = np.uint64(0xFFFF)
_IH_SCALE = 1.0 / math.sqrt(4.0 * (65536.0**2 - 1.0) / 12.0)


@jit
def _mix(z: np.uint64) -> np.uint64:
    z = z + _GOLDEN
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@jit
def normal_scalar(key: np.uint64, step: int, channel: int) -> float:
    """Approximately standard normal sample for ``(key, step, channel)``.

    Irwin-Hall: the sum of four 16-bit uniforms of one hash, centred and
    scaled to unit variance; bounded at +-sqrt(12) = +-3.46 sigma, excess
    kurtosis -0.3. No transcendental function, so it is cheap in the kernel.
    """
    # SplitMix64: the output function on the Weyl sequence key + (counter + 1) * golden
    z = _mix(key + np.uint64(step * N_CHANNELS + channel) * _GOLDEN)
    # the four 16-bit fields summed as integers (below 2^18: one exact conversion)
    total = (z & _MASK16) + ((z >> _S16) & _MASK16) + ((z >> _S32) & _MASK16) + (z >> _S48)
    # four U(0, 65535) sum: mean 2 * 65535, variance 4 * (65536^2 - 1) / 12
    return (float(np.int64(total)) - 131070.0) * _IH_SCALE


@jit
def _gaussian_batch(keys, steps, channels, out):  # pragma: no cover - compiled
    for i in range(out.size):
        out[i] = normal_scalar(keys[i], steps[i], channels[i])


def gaussian(key: ArrayLike, step: ArrayLike, channel: ArrayLike) -> NDArray[np.float64]:
    """Noise samples for broadcast ``(key, step, channel)`` arrays (for tests and tools).

    Returns
    -------
    ndarray
        Approximately standard normal values (bounded at +-3.46), shape of the
        broadcast inputs.
    """
    k, s, c = np.broadcast_arrays(np.asarray(key, np.uint64), np.asarray(step, np.int64),
                                  np.asarray(channel, np.int64))
    out = np.empty(k.shape)
    _gaussian_batch(k.ravel(), s.ravel(), c.ravel(), out.reshape(-1))
    return out
