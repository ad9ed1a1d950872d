"""Compilation helpers: serial and parallel builds stay distinct, also in the disk cache."""

import numpy as np
from numba import prange

from wmr_gym import _kernel
from wmr_gym._jit import PARALLEL_MIN_ROWS, batched
from wmr_gym.trajectories import _smooth_tables


def test_parallel_build_has_its_own_cache_entry():
    # numba keys its disk cache by name and line only: with one name the parallel
    # dispatcher loaded the serial machine code and never used a second thread
    for kernel in (_kernel._step_rows, _smooth_tables):
        serial, parallel = kernel.serial, kernel.parallel
        assert parallel.targetoptions.get("parallel") and not serial.targetoptions.get("parallel")
        assert (parallel._cache._cache_file._index_name
                != serial._cache._cache_file._index_name)


def test_batched_picks_the_build_by_rows_and_both_agree():
    def double(x, out):
        for i in prange(x.size):
            out[i] = 2.0 * x[i]

    fn = batched.at_least(3)(double)
    assert fn.min_rows == 3 and batched(double).min_rows == PARALLEL_MIN_ROWS
    x = np.arange(10.0)
    a, b = np.empty(10), np.empty(10)
    fn.serial(x, a)
    fn(10, x, b)  # 10 >= 3: the parallel build
    np.testing.assert_array_equal(a, 2 * x)
    np.testing.assert_array_equal(b, 2 * x)
