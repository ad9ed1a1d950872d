"""The spline's knot system: closed forms of the natural cubic spline, and
linear memory for long CSV logs."""

import tracemalloc

import numpy as np
import pytest

from wmr_gym.references.splines import (
    SplineReference,
    _natural_second_derivatives,
    dense_second_derivatives,
)


@pytest.mark.parametrize("n", [2, 3, 7, 200])
def test_tridiagonal_solve_equals_the_dense_system(n):
    rng = np.random.default_rng(n)
    t = np.cumsum(rng.uniform(0.01, 1.0, n))
    y = rng.normal(size=(n, 2))
    np.testing.assert_allclose(_natural_second_derivatives(t, y), dense_second_derivatives(t, y),
                               atol=1e-9)


def test_spline_is_natural_c2_and_interpolates():
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.uniform(0.2, 1.0, 12))
    pts = rng.normal(size=(12, 2))
    ref = SplineReference(t, pts)
    knots = ref.knots
    p, dp, ddp = ref.local_flat_outputs(knots)
    np.testing.assert_allclose(p, pts, atol=1e-12)
    np.testing.assert_allclose(ddp[[0, -1]], 0.0, atol=1e-12)  # natural ends
    eps = 1e-7  # first and second derivatives continuous across interior knots
    left = ref.local_flat_outputs(knots[1:-1] - eps)
    right = ref.local_flat_outputs(knots[1:-1] + eps)
    np.testing.assert_allclose(left[1], right[1], atol=1e-5)
    np.testing.assert_allclose(left[2], right[2], atol=1e-4)


def test_linear_data_gives_a_straight_line_at_constant_speed():
    t = np.linspace(0.0, 10.0, 50) ** 1.3  # uneven knots
    pts = np.column_stack([2.0 * t, -0.5 * t])
    ref = SplineReference(t, pts)
    tt = np.linspace(0.0, ref.duration, 333)
    p, dp, ddp = ref.local_flat_outputs(tt)
    np.testing.assert_allclose(p, np.column_stack([2.0 * tt, -0.5 * tt]), atol=1e-9)
    np.testing.assert_allclose(dp[:-1], np.tile([2.0, -0.5], (332, 1)), atol=1e-9)
    np.testing.assert_allclose(ddp, 0.0, atol=1e-9)


def test_an_hour_of_csv_at_20_hz_loads_in_linear_memory(tmp_path):
    rows = 72000
    t = np.arange(rows) / 20.0
    data = np.column_stack([t, 0.3 * t, np.sin(0.01 * t)])
    path = tmp_path / "hour.csv"
    np.savetxt(path, data, delimiter=",", header="t,x,y", comments="")
    tracemalloc.start()
    ref = SplineReference.from_csv(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    # a dense n x n system would need 41 GB; the banded solve a few arrays of n
    assert peak < 100 * rows * 8 * 3, f"peak {peak / 1e6:.1f} MB"
    assert ref.duration == pytest.approx(t[-1])
    p, _, _ = ref.local_flat_outputs(t[::997])
    np.testing.assert_allclose(p, data[::997, 1:], atol=1e-9)
