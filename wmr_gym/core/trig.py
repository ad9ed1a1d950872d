"""Sine and cosine of small angles by polynomial, for the compiled kernels.

The kernel turns headings by small angles many times per step (``omega h / 2``
on each substep, the localization noise on the heading). For
``|a| <= SMALL_ANGLE`` the Taylor series below, truncated after the ``a^12``
term (after ``a^8`` for ``|a| <= TINY_ANGLE``), is exact to double rounding
(the first omitted term is below ``3e-17`` relative), and it is several times
cheaper than ``libm``'s sine and cosine; larger angles fall back to :mod:`math`.
"""

from __future__ import annotations

import math

from wmr_gym.core.jit import jit, lane_jit

__all__ = ["SMALL_ANGLE", "TINY_ANGLE", "SMALL_SLOPE", "sinc_cos_scalar", "sinc_cos_poly_scalar",
           "atan2_small_scalar", "atan2_series_scalar", "atan2_in_series_range"]

#: Largest ``|a|`` [rad] that :func:`sinc_cos_scalar` evaluates by polynomial.
SMALL_ANGLE = 0.25

#: Below this ``|a|`` [rad] a shorter polynomial is exact to rounding (the
#: kernel's turns ``omega h / 2`` are almost always this small).
TINY_ANGLE = 0.1

# Taylor coefficients in q = a^2 (multiplications only: a division at the head
# of a Horner chain would add its latency to every evaluation)
_S3, _S5, _S7, _S9, _S11, _S13 = (-1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0,
                                  -1.0 / 39916800.0, 1.0 / 6227020800.0)
_C2, _C4, _C6, _C8, _C10, _C12 = (-0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0,
                                  -1.0 / 3628800.0, 1.0 / 479001600.0)


@jit
def sinc_cos_poly_scalar(a: float) -> tuple[float, float]:
    """:func:`sinc_cos_scalar` for ``|a| <= SMALL_ANGLE`` [rad] only: the polynomials
    alone, with no library call, so that a loop over many angles vectorizes
    (its result for a larger ``|a|`` is not the sine's)."""
    q = a * a
    if abs(a) <= TINY_ANGLE:
        sinc = 1.0 + q * (_S3 + q * (_S5 + q * (_S7 + q * _S9)))
        cos = 1.0 + q * (_C2 + q * (_C4 + q * (_C6 + q * _C8)))
    else:
        sinc = 1.0 + q * (_S3 + q * (_S5 + q * (_S7 + q * (_S9 + q * (_S11 + q * _S13)))))
        cos = 1.0 + q * (_C2 + q * (_C4 + q * (_C6 + q * (_C8 + q * (_C10 + q * _C12)))))
    return sinc, cos


@jit
def sinc_cos_scalar(a: float) -> tuple[float, float]:
    """``(sin(a) / a, cos(a))`` for one angle ``a`` [rad] (``sin(0) / 0 = 1``).

    Multiplying the first by ``a`` gives ``sin(a)``; the ratio itself is the
    ``omega -> 0`` series of the exact unicycle step (docs/math.md §1).
    For ``|a| <= TINY_ANGLE`` the series stop after the ``a^8`` terms (the
    first omitted one is below ``3e-17``), up to ``SMALL_ANGLE`` after the
    ``a^12`` terms (below ``1e-17``); beyond, :mod:`math` evaluates them.
    """
    if abs(a) <= SMALL_ANGLE:
        return sinc_cos_poly_scalar(a)
    return math.sin(a) / a, math.cos(a)


#: Largest ``|y / x|`` (``x > 0``) that :func:`atan2_small_scalar` evaluates by polynomial.
SMALL_SLOPE = 0.1

_ATAN = tuple((-1.0) ** k / (2 * k + 1) for k in range(1, 9))  # z^3 .. z^17


@jit
def atan2_in_series_range(y: float, x: float) -> bool:
    """Whether :func:`atan2_series_scalar` gives ``atan2(y, x)``: ``x > 0`` and
    ``|y| <= SMALL_SLOPE x`` (with ``&``, no branch, so that a loop of it vectorizes)."""
    return (x > 0.0) & (abs(y) <= SMALL_SLOPE * x)


@lane_jit
def atan2_series_scalar(y: float, x: float) -> float:
    """:func:`atan2_small_scalar` where ``x > 0`` and ``|y| <= SMALL_SLOPE x`` only:
    the series alone, with no library call, so that a loop over many rows
    vectorizes (elsewhere its result is not the angle)."""
    z = y / x
    q = z * z
    p = _ATAN[7]
    for c in (_ATAN[6], _ATAN[5], _ATAN[4], _ATAN[3], _ATAN[2], _ATAN[1], _ATAN[0]):
        p = c + q * p
    return z + z * q * p


@jit
def atan2_small_scalar(y: float, x: float) -> float:
    """``atan2(y, x)`` [rad], by the Taylor series of ``atan(y / x)`` when ``x > 0``
    and ``|y| <= SMALL_SLOPE x`` (through ``z^17``: the first omitted term is
    below ``1e-19`` relative), by :mod:`math` otherwise. It turns the heading
    of a streamed reference by the small angle between successive velocities.
    """
    if atan2_in_series_range(y, x):
        return atan2_series_scalar(y, x)
    return math.atan2(y, x)
