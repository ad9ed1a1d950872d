"""The counter-based noise: moments, independence, determinism."""

import numpy as np

from wmr_gym.robot.noise import gaussian


def test_moments_and_bounds():
    z = gaussian(np.uint64(12345), np.arange(200_000), 0)
    assert abs(z.mean()) < 0.01 and abs(z.std() - 1) < 0.01
    assert np.abs(z).max() <= np.sqrt(12)
    kurt = np.mean(z**4) - 3
    assert abs(kurt + 0.3) < 0.05  # Irwin-Hall(4)


def test_channels_and_keys_independent_and_repeatable():
    steps = np.arange(50_000)
    a = gaussian(np.uint64(1), steps, 0)
    b = gaussian(np.uint64(1), steps, 1)
    c = gaussian(np.uint64(2), steps, 0)
    assert abs(np.corrcoef(a, b)[0, 1]) < 0.02 and abs(np.corrcoef(a, c)[0, 1]) < 0.02
    assert abs(np.corrcoef(a[1:], a[:-1])[0, 1]) < 0.02
    np.testing.assert_array_equal(a, gaussian(np.uint64(1), steps, 0))
