"""Small-angle polynomials of the kernel against libm's sine and cosine."""

import math

import numpy as np
import pytest

from wmr_gym.core.trig import (
    SMALL_ANGLE,
    SMALL_SLOPE,
    TINY_ANGLE,
    atan2_small_scalar,
    sinc_cos_scalar,
)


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


def test_small_atan2_matches_libm_to_rounding():
    rng = np.random.default_rng(0)
    x = rng.uniform(1e-3, 5.0, 4000)
    slopes = np.concatenate([rng.uniform(-SMALL_SLOPE, SMALL_SLOPE, 4000 - 6),
                             [0.0, SMALL_SLOPE, -SMALL_SLOPE, 1e-300, 0.5, -3.0]])
    for xi, zi in zip(x.tolist(), slopes.tolist(), strict=True):
        y = zi * xi
        assert atan2_small_scalar(y, xi) == pytest.approx(math.atan2(y, xi), rel=3e-16, abs=0.0)
    for y, x in ((0.01, -1.0), (-0.2, -0.5), (1.0, 0.0), (0.0, 0.0), (-0.0, -1.0)):
        assert atan2_small_scalar(y, x) == math.atan2(y, x)  # outside: libm itself
