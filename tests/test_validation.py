"""Bad input, tried as a user would: each call fails with an error that names the
argument, before any state, generator or file has changed (or is accepted when
the value is valid)."""

import copy
import re
import warnings

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import wmr_gym
from wmr_gym import ENV_ID, UnicyclePostureEnv, UnicycleTrackingEnv, UnicycleTrackingVectorEnv
from wmr_gym.evaluation import Scenario

BAD_ACTIONS = [
    ("abc", "real numbers"), ({"v": 1}, "real numbers"), (None, "real numbers"),
    ([[0.1, 0.2], [0.3]], "real numbers"), (np.array([1 + 2j, 0.0]), "real numbers"),
    (np.array([True, False]), "real numbers"), (np.zeros((1, 2)), "shape"),
    (np.zeros((2, 1)), "shape"), (np.zeros(3), "shape"), ([np.nan, 0.0], "finite"),
    ([0.0, np.inf], "finite"),
]


def _state(env):
    sim = env.unwrapped.sim
    return copy.deepcopy((sim._st, sim._out))


def _same(a, b):
    for x, y in zip(a[0] + a[1], b[0] + b[1], strict=True):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("action, message", BAD_ACTIONS)
def test_single_env_rejects_bad_actions_and_keeps_its_state(action, message):
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    before = _state(env)
    with pytest.raises(ValueError, match=f"action: .*{message}"):
        env.step(action)
    _same(before, _state(env))


@pytest.mark.parametrize("action, message", BAD_ACTIONS[:4] + BAD_ACTIONS[9:])
def test_vector_env_rejects_the_same_actions(action, message):
    venv = gym.make_vec(ENV_ID, num_envs=1)
    venv.reset(seed=0)
    before = _state(venv)
    batched = action if isinstance(action, (str, dict)) or action is None else [action]
    with pytest.raises(ValueError, match=f"action: .*{message}"):
        venv.step(batched)
    _same(before, _state(venv))


def test_integer_actions_are_real_numbers():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    env.step(np.array([1, 0], dtype=np.int64))
    venv = gym.make_vec(ENV_ID, num_envs=2)
    venv.reset(seed=0)
    venv.step(np.ones((2, 2), dtype=np.int32))


def test_step_before_reset_raises_on_raw_and_vector_envs():
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        UnicycleTrackingEnv().step(np.zeros(2))
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        UnicycleTrackingVectorEnv(3).step(np.zeros((3, 2)))


def test_step_after_the_end_raises_until_reset():
    env = UnicycleTrackingEnv(trajectory="line", trajectory_kwargs={"duration": 0.1})
    env.reset(seed=0)
    for _ in range(2):
        *_, truncated, _ = env.step(np.zeros(2))
    assert truncated
    t = env.sim.time[0]
    with pytest.raises(gym.error.ResetNeeded, match="the episode ended"):
        env.step(np.zeros(2))
    assert env.sim.time[0] == t  # time did not run past the reference
    env.reset()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.step(np.zeros(2))


@pytest.mark.parametrize("options", [{"initial_pose": (0.0, np.nan, 0.0)},
                                     {"initial_pose": (1.0, 2.0)}, {"initial_pose": "home"},
                                     {"goal": 1}, "not a dict"])
def test_rejected_reset_leaves_the_generator_alone(options):
    env, control = gym.make(ENV_ID), gym.make(ENV_ID)
    env.reset(seed=1)
    control.reset(seed=1)
    with pytest.raises(ValueError, match="initial_pose|reset options"):
        env.reset(seed=99, options=options)
    np.testing.assert_array_equal(env.reset()[0], control.reset()[0])
    venv, vcontrol = gym.make_vec(ENV_ID, num_envs=3), gym.make_vec(ENV_ID, num_envs=3)
    venv.reset(seed=1)
    vcontrol.reset(seed=1)
    with pytest.raises(ValueError, match="initial_pose|reset options"):
        venv.reset(seed=99, options=options)
    np.testing.assert_array_equal(venv.reset()[0], vcontrol.reset()[0])


@pytest.mark.parametrize("seed", [-1, 1.5, "7", True, [1, 2]])
def test_bad_seeds_name_the_seed(seed):
    env = gym.make_vec(ENV_ID, num_envs=3)
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=seed)


def test_numpy_scalars_are_numbers():
    env = gym.make(ENV_ID, dt=np.float32(0.05), v_max=np.float64(1.0),
                   conditions={"preset": "harsh", "delay_steps": np.int64(2),
                               "lag_tau": np.float32(0.1)},
                   observation={"preview_steps": np.int64(2), "preview_stride": np.int32(3)})
    env.reset(seed=np.int64(4))
    cfg = env.unwrapped.config
    assert type(cfg.dt) is float and type(cfg.conditions.delay_steps) is int
    assert type(cfg.observation.preview_steps) is int
    venv = gym.make_vec(ENV_ID, num_envs=np.int64(3))
    assert venv.num_envs == 3 and type(venv.num_envs) is int


@pytest.mark.parametrize("kwargs, message", [
    ({"observation": {"preview_steps": 10**6}}, "preview_steps: must be at most 1000"),
    ({"observation": {"preview_stride": 10**6}}, "preview_stride: must be at most 1000"),
    ({"conditions": {"substeps": 10**9}}, "substeps: must be at most 1000"),
    ({"conditions": {"delay_steps": 10**6}}, "delay_steps: must be at most 1000"),
    ({"trajectory": "circle", "trajectory_kwargs": {"duration": 1e9}}, "trajectory: an episode of"),
    ({"conditions": {"loc_noise_theta": 10.0}}, "loc_noise_theta: must be at most"),
    ({"conditions": {"process_noise_v": 1e300}}, "process_noise_v: must be at most"),
    ({"initial_error": {"position_max": 1e9}}, "position_max: must be at most"),
])
def test_sizes_with_no_sane_use_are_refused_with_the_bound(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gym.make(ENV_ID, **kwargs)


def test_huge_batches_are_refused_before_allocating():
    with pytest.raises(ValueError, match="num_envs: at most"):
        UnicycleTrackingVectorEnv(1 << 30)
    class Tabulated(wmr_gym.ReferenceDistribution):  # a distribution that is not streamed
        duration = 3600.0
        n_uniforms = 1

        def from_uniforms(self, u):
            raise AssertionError("never drawn")

    with pytest.raises(ValueError, match="GiB"):
        UnicycleTrackingVectorEnv(100_000, trajectory=Tabulated())


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(theta=st.floats(-1e6, 1e6), x=st.floats(-1e6, 1e6), noise_xy=st.floats(0, 100),
       noise_theta=st.floats(0, np.pi), preview=st.integers(0, 3))
def test_observation_stays_in_its_space(theta, x, noise_xy, noise_theta, preview):
    env = UnicycleTrackingEnv(
        conditions={"preset": "harsh", "loc_noise_xy": noise_xy, "loc_noise_theta": noise_theta},
        observation={"preview_steps": preview, "previous_action": True})
    obs, _ = env.reset(seed=0, options={"initial_pose": (x, -x, theta)})
    assert env.observation_space.contains(obs), obs
    for a in ([1.0, 1.0], [-1.0, 0.3], [0.0, -1.0]):
        obs, _, terminated, truncated, _ = env.step(np.array(a))
        assert env.observation_space.contains(obs), obs
        if terminated or truncated:
            break


@pytest.mark.parametrize("pose, message", [
    ((0.0, 0.0, 1e18), "|theta| must be at most 1e+06 rad"),
    ((1e300, -1e300, 1e300), "|x|, |y| must be at most 1e+06 m"),
    ((2e6, 0.0, 0.0), "|x|, |y| must be at most 1e+06 m"),
    ((0.0, 0.0, "north"), "real numbers of shape (3,)"),
])
@pytest.mark.parametrize("env_class", [UnicycleTrackingEnv, UnicyclePostureEnv])
def test_poses_beyond_meaning_are_refused_with_the_bound(env_class, pose, message):
    """Given poses go through one check (core.validation.check_poses) in both tasks:
    bounds instead of headings wrapped to nonsense and positions that overflow."""
    env = env_class()
    with pytest.raises(ValueError, match=re.escape(message)):
        env.reset(seed=0, options={"initial_pose": pose})
    env.reset(seed=0, options={"initial_pose": (1e6, -1e6, -1e6)})  # the bounds themselves


def test_warn_infeasible_takes_only_a_bool():
    with pytest.raises(ValueError, match="env.warn_infeasible: must be True or False, got 'no'"):
        UnicycleTrackingEnv(warn_infeasible="no")


@pytest.mark.parametrize("kwargs, field", [
    ({"conditions": "stormy"}, "Scenario.conditions"),
    ({"initial_error": "huge"}, "Scenario.initial_error"),
    ({"robot": "r2d2"}, "Scenario.robot"),
    ({"robot": {"name": "mine", "v_max": 1.0}}, "missing field"),
    ({"gains": {"linearized": {"zeta2": 1.0}}}, "unknown gain"),
    ({"gains": {"pid": {}}}, "unknown policy"),
    ({"episodes": 0}, "episodes"), ({"episodes": 2.5}, "episodes"),
    ({"dt": 0.0}, "dt"), ({"duration": float("nan")}, "duration"),
    ({"trajectory": "zigzag"}, "trajectory"),
])
def test_scenarios_are_checked_at_construction(kwargs, field):
    with pytest.raises(ValueError, match=field):
        Scenario("bad", **kwargs)


def test_robot_dict_starts_from_a_named_preset_only():
    env = gym.make(ENV_ID, robot={"preset": "turtlebot3_burger", "v_max": 0.2})
    robot = env.unwrapped.config.robot
    burger = wmr_gym.ROBOTS["turtlebot3_burger"]
    assert robot.v_max == 0.2 and robot.track_width == burger.track_width


def test_damaged_agent_files_name_the_file(tmp_path):
    pytest.importorskip("stable_baselines3")
    import shutil
    from pathlib import Path

    from wmr_gym.sb3 import load_agent

    source = Path(__file__).parents[1] / "agents" / "pretrained" / "ppo_s0"
    agent = tmp_path / "ppo"
    shutil.copytree(source, agent)
    load_agent(agent)  # intact
    data = (agent / "best_model.zip").read_bytes()
    (agent / "best_model.zip").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="best_model.zip: no 'data' entry; cut"):
        load_agent(agent)
    shutil.copy(source / "best_model.zip", agent / "best_model.zip")
    stats = agent / "best_model_vecnormalize.pkl"
    stats.write_bytes(stats.read_bytes()[:100])
    with pytest.raises(ValueError, match="best_model_vecnormalize.pkl: not loadable"):
        load_agent(agent)
    (agent / "config.json").write_text("{ truncated")
    with pytest.raises(ValueError, match="config.json: not a readable agent config"):
        load_agent(agent)


def test_sb3_vec_env_checks_every_group_before_stepping():
    pytest.importorskip("stable_baselines3")
    from wmr_gym.sb3 import make_sb3_vec_env

    env = make_sb3_vec_env(4, conditions=["realistic", "harsh"], seed=0)
    control = make_sb3_vec_env(4, conditions=["realistic", "harsh"], seed=0)
    env.reset()
    control.reset()
    bad = np.zeros((4, 2), dtype=np.float32)
    bad[3, 0] = np.nan  # a row of the second group
    with pytest.raises(ValueError, match="finite"):
        env.step(bad)
    good = np.full((4, 2), 0.3, dtype=np.float32)
    np.testing.assert_array_equal(env.step(good)[0], control.step(good)[0])
