"""Batched uniform draws: the same numbers as one rng.random call per generator."""

import copy

import numpy as np

from wmr_gym._random import uniforms


def test_uniforms_equal_rng_random_and_advance_the_generators_alike():
    rngs = [np.random.default_rng(s) for s in range(7)]
    twins = copy.deepcopy(rngs)
    for n in (33, 1, 0, 6):
        np.testing.assert_array_equal(uniforms(rngs, n), np.stack([r.random(n) for r in twins]))
    # the generators' states moved exactly as with Generator.random
    np.testing.assert_array_equal([r.random() for r in rngs], [r.random() for r in twins])
    assert uniforms([], 5).shape == (0, 5)


def test_other_bit_generators_fall_back_to_generator_random():
    rngs = [np.random.Generator(np.random.MT19937(1)), np.random.default_rng(2)]
    twins = copy.deepcopy(rngs)
    np.testing.assert_array_equal(uniforms(rngs, 9), np.stack([r.random(9) for r in twins]))
