"""SB3 VecEnv adapter: step-by-step conformance with SB3's DummyVecEnv of single envs."""

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor, VecNormalize  # noqa: E402

from wmr_gym import ENV_ID  # noqa: E402
from wmr_gym.sb3 import SB3VecEnv, make_sb3_vec_env  # noqa: E402

# short episodes and a small loss bound, so that both time-outs and failures happen
OPTS = {"trajectory": "random", "conditions": "realistic", "initial_error": "large",
        "trajectory_kwargs": {"duration": 1.5}, "max_position_error": 2.2,
        "observation": {"preview_steps": 2, "previous_action": True}}


def _dummy(n, seed, **opts):
    env = DummyVecEnv([lambda: gym.make(ENV_ID, **opts) for _ in range(n)])
    env.seed(seed)
    return env


def test_steps_match_dummy_vec_env_step_by_step():
    n, seed, steps = 6, 3, 150
    ours = make_sb3_vec_env(n, seed=seed, **OPTS)
    ref = _dummy(n, seed, **OPTS)
    np.testing.assert_array_equal(ours.reset(), ref.reset())
    rng = np.random.default_rng(1)
    timeouts = failures = 0
    for _ in range(steps):
        action = rng.uniform(-1.2, 1.2, (n, 2)).astype(np.float32)
        o1, r1, d1, i1 = ours.step(action)
        o2, r2, d2, i2 = ref.step(action)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_allclose(r1, r2, rtol=0, atol=1e-6)
        assert r1.dtype == r2.dtype == np.float32
        np.testing.assert_array_equal(d1, d2)
        for a, b in zip(i1, i2, strict=True):
            assert a["TimeLimit.truncated"] == b["TimeLimit.truncated"]
            assert ("terminal_observation" in a) == ("terminal_observation" in b)
            if "terminal_observation" in a:
                np.testing.assert_array_equal(a["terminal_observation"],
                                              b["terminal_observation"])
                timeouts += b["TimeLimit.truncated"]
                failures += not b["TimeLimit.truncated"]
    assert timeouts > 0 and failures > 0  # both kinds of episode end were compared


def test_mixture_groups_follow_their_conditions():
    env = make_sb3_vec_env(5, conditions=["ideal", "harsh"], seed=0, trajectory="circle")
    assert [g.num_envs for g in env.groups] == [3, 2]
    assert env.get_attr("config", [0])[0].conditions.delay_steps == 0
    assert env.get_attr("config", [4])[0].conditions.delay_steps == 3
    obs = env.reset()
    assert obs.shape == (5, 5)
    # the first row of each group is seeded like a single env with seed 0 + row
    single = gym.make(ENV_ID, trajectory="circle", conditions="harsh")
    np.testing.assert_array_equal(single.reset(seed=3)[0], obs[3])


def test_info_keys_are_copied_per_row():
    env = make_sb3_vec_env(3, seed=0, info_keys=("error", "command"), trajectory="line")
    env.reset()
    _, _, _, infos = env.step(np.zeros((3, 2), np.float32))
    assert set(infos[0]) == {"error", "command", "TimeLimit.truncated"}
    assert infos[2]["error"].shape == (3,)
    with pytest.raises(ValueError, match="info_keys"):
        bad = make_sb3_vec_env(2, info_keys=("nope",))
        bad.reset()


def test_set_options_initial_pose_and_bad_input():
    env = make_sb3_vec_env(2, seed=0, trajectory="line", conditions="ideal")
    env.set_options({"initial_pose": (0.0, 1.0, 0.0)})
    env.reset()
    np.testing.assert_allclose(env.groups[0].sim.pose, [[0, 1, 0], [0, 1, 0]])
    with pytest.raises(ValueError, match="same_step"):
        from wmr_gym import UnicycleTrackingVectorEnv

        SB3VecEnv(UnicycleTrackingVectorEnv(2))
    with pytest.raises(ValueError, match="n_envs"):
        make_sb3_vec_env(1, conditions=["ideal", "harsh"])
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full((2, 2), np.nan, np.float32))


def test_sb3_wrappers_and_checker_accept_it():
    env = VecNormalize(VecMonitor(make_sb3_vec_env(4, seed=0)), norm_reward=False)
    env.reset()
    for _ in range(450):  # past the end of a 20 s episode: VecMonitor reports it
        _, _, dones, infos = env.step(np.zeros((4, 2), np.float32))
        if dones.any():
            assert "episode" in infos[int(np.flatnonzero(dones)[0])]
            break
    else:
        pytest.fail("no episode ended")
    check_env(gym.make(ENV_ID), warn=True)
