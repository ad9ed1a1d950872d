"""Sine and cosine of small angles by polynomial, for the compiled kernels.

The kernel turns headings by small angles many times per step (``omega h / 2``
on each substep, the localization noise on the heading). For
``|a| <= SMALL_ANGLE`` the Taylor series below, truncated after the ``a^12``
term, is exact to double rounding (the first omitted term is below
``1e-17`` relative), and it is several times cheaper than ``libm``'s sine and
cosine; larger angles fall back to :mod:`math`.
"""

from __future__ import annotations

import math

from wmr_gym._jit import jit

__all__ = ["SMALL_ANGLE", "sinc_cos_scalar"]

#: Largest ``|a|`` [rad] that :func:`sinc_cos_scalar` evaluates by polynomial.
SMALL_ANGLE = 0.25


@jit
def sinc_cos_scalar(a: float) -> tuple[float, float]:
    """``(sin(a) / a, cos(a))`` for one angle ``a`` [rad] (``sin(0) / 0 = 1``).

    Multiplying the first by ``a`` gives ``sin(a)``; the ratio itself is the
    ``omega -> 0`` series of the exact unicycle step (tracking-control.md §1).
    """
    if abs(a) <= SMALL_ANGLE:
        q = a * a
        sinc = 1.0 + q * (-1.0 / 6.0 + q * (1.0 / 120.0 + q * (-1.0 / 5040.0 + q * (
            1.0 / 362880.0 + q * (-1.0 / 39916800.0 + q / 6227020800.0)))))
        cos = 1.0 + q * (-0.5 + q * (1.0 / 24.0 + q * (-1.0 / 720.0 + q * (1.0 / 40320.0 + q * (
            -1.0 / 3628800.0 + q / 479001600.0)))))
        return sinc, cos
    return math.sin(a) / a, math.cos(a)
