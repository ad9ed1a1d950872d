"""Under load: memory stays flat over a long run of a large vector env, and many
envs in one process step as each does alone."""

import gc
import os

import numpy as np
import pytest

from wmr_gym.envs.vector_env import UnicycleTrackingVectorEnv

#: Allowed growth of the resident memory over the soak, after warm-up [MiB]: the
#: arrays the env returns are new each step (:meth:`new_outputs`), so a leak of one
#: step's outputs (4096 rows x ~100 float64) would add 3 MiB per step, 9 GiB in all.
RSS_GROWTH_MIB = 8.0


def _rss_mib():
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


@pytest.mark.slow(seconds=15)
@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="needs Linux's /proc")
def test_memory_is_flat_over_a_long_run_of_a_large_vector_env():
    n, warm, steps = 4096, 500, 6000
    env = UnicycleTrackingVectorEnv(n, conditions="harsh")
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (64, n, 2)).astype(np.float32)
    for k in range(warm):
        env.step(actions[k % 64])
    gc.collect()
    before = _rss_mib()
    for k in range(steps):
        obs, *_ = env.step(actions[k % 64])
    gc.collect()
    after = _rss_mib()
    assert np.isfinite(obs).all()
    assert after - before <= RSS_GROWTH_MIB, (before, after)


@pytest.mark.slow(seconds=5)
def test_sixteen_envs_in_one_process_step_as_each_does_alone():
    def actions(i, k):
        return np.random.default_rng([i, k]).uniform(-1, 1, (8, 2)).astype(np.float32)

    envs = [UnicycleTrackingVectorEnv(8, conditions="harsh") for _ in range(16)]
    together = [[env.reset(seed=100 * i)[0].copy()] for i, env in enumerate(envs)]
    for k in range(300):  # interleaved, with autoresets
        for i, env in enumerate(envs):
            together[i].append(env.step(actions(i, k))[0].copy())
    for i in (0, 7, 15):
        alone = UnicycleTrackingVectorEnv(8, conditions="harsh")
        obs = [alone.reset(seed=100 * i)[0].copy()]
        obs += [alone.step(actions(i, k))[0].copy() for k in range(300)]
        np.testing.assert_array_equal(np.array(obs), np.array(together[i]))
