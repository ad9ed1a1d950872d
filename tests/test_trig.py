"""Small-angle polynomials of the kernel against libm's sine and cosine."""

import math

import numpy as np
import pytest

from wmr_gym._trig import SMALL_ANGLE, TINY_ANGLE, sinc_cos_scalar


def test_sinc_and_cos_match_libm_to_rounding():
    angles = np.concatenate([
        np.linspace(-SMALL_ANGLE, SMALL_ANGLE, 2001),  # the polynomial branches
        np.linspace(-TINY_ANGLE, TINY_ANGLE, 2001),
        [0.0, 1e-300, -5e-9, np.nextafter(TINY_ANGLE, 1.0), np.nextafter(SMALL_ANGLE, 1.0),
         0.3, -1.0, 3.0, 40.0],
    ])
    for a in angles.tolist():
        sinc, cos = sinc_cos_scalar(a)
        assert sinc == pytest.approx(math.sin(a) / a if a else 1.0, rel=4e-16, abs=0.0), a
        assert cos == pytest.approx(math.cos(a), rel=4e-16, abs=1e-16), a
        assert a * sinc == pytest.approx(math.sin(a), rel=4e-16, abs=1e-300), a
