"""Batched uniform draws: the same numbers as one rng.random call per generator."""

import copy

import numpy as np

from wmr_gym.core.rng import uniforms


def test_uniforms_equal_rng_random_and_advance_the_generators_alike():
    rngs = [np.random.default_rng(s) for s in range(7)]  # enough for the compiled path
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


def test_generator_bank_draws_by_row_and_survives_pickling():
    import pickle

    from wmr_gym.core.rng import GeneratorBank

    bank = GeneratorBank([np.random.default_rng(s) for s in range(5)])
    twins = copy.deepcopy(list(bank.generators))
    rows = np.array([3, 0, 4])
    np.testing.assert_array_equal(bank.uniforms(rows, 8), np.stack([twins[i].random(8)
                                                                    for i in rows]))
    clone = pickle.loads(pickle.dumps(bank))  # new generators, addresses found anew
    np.testing.assert_array_equal(clone.uniforms(rows, 4), bank.uniforms(rows, 4))
    mixed = GeneratorBank([np.random.Generator(np.random.MT19937(1)), np.random.default_rng(1)])
    expect = [np.random.Generator(np.random.MT19937(1)).random(3)]
    np.testing.assert_array_equal(mixed.uniforms(np.array([0]), 3), expect)
