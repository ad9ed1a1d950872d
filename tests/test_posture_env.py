"""The posture envs: API conformance, determinism, goals, success, reward, bad input."""

import math
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from wmr_gym import POSTURE_ENV_ID
from wmr_gym.envs.posture import UnicyclePostureEnv, UnicyclePostureVectorEnv
from wmr_gym.tasks.posture import (
    GOALS,
    GoalDistribution,
    compose,
    invert,
    polar_coordinates,
    relative_pose,
)

OPTS = [
    {},
    {"conditions": "ideal", "goals": "rotation"},
    {"conditions": "harsh", "goals": "behind", "observation": {"previous_action": True}},
    {"goal": (1.0, -2.0, 0.5), "goals": "lateral"},
]


@pytest.mark.parametrize("opts", OPTS)
def test_gymnasium_check_env_is_silent(opts):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(POSTURE_ENV_ID, **opts).unwrapped, skip_render_check=True)


@pytest.mark.parametrize("opts", OPTS[:3])
def test_sb3_check_env_is_silent(opts):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_checker.check_env(UnicyclePostureEnv(**opts), warn=True)


def test_make_by_module_id_and_make_vec():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make("wmr_gym:wmr_gym/UnicyclePosture-v0")
        env.reset(seed=0)
        for _ in range(5):
            env.step(env.action_space.sample())
    venv = gym.make_vec(POSTURE_ENV_ID, num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(venv.unwrapped, UnicyclePostureVectorEnv)


def rollout(env, seed, n=80):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = [obs]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        out.append(np.r_[obs, r, info["pose"]])
        if term or trunc:
            break
    return out


def test_seeded_determinism_and_pickling():
    env = gym.make(POSTURE_ENV_ID, conditions="harsh")
    a, b = rollout(env, 3), rollout(env, 3)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(rollout(env, 4)[0], a[0])
    clone = pickle.loads(pickle.dumps(env.unwrapped))
    assert all(np.array_equal(x, y) for x, y in zip(rollout(clone, 3), a, strict=True))


@pytest.mark.parametrize("mode", ["same_step", "next_step"])
def test_vector_rows_equal_single_envs_with_seeds_s_plus_i(mode):
    n, steps, seed = 5, 150, 21
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, n, 2)).astype(np.float32)
    opts = {"conditions": "harsh", "goals": "any", "duration": 5.0}
    venv = UnicyclePostureVectorEnv(n, autoreset_mode=mode, **opts)
    obs, _ = venv.reset(seed=seed)
    v_obs, v_rew = [obs.copy()], []
    for k in range(steps):
        obs, rew, _, _, _ = venv.step(actions[k])
        v_obs.append(obs.copy())
        v_rew.append(rew.copy())
    for i in range(n):
        env = UnicyclePostureEnv(**opts)
        obs, _ = env.reset(seed=seed + i)
        np.testing.assert_array_equal(obs, v_obs[0][i])
        for k in range(steps):
            obs, rew, term, trunc, _ = env.step(actions[k, i])
            if term or trunc:
                break
            np.testing.assert_array_equal(obs, v_obs[k + 1][i])
            assert rew == v_rew[k][i]


def test_observation_is_the_goal_error_and_its_polar_coordinates():
    env = UnicyclePostureEnv(conditions="ideal")
    obs, info = env.reset(seed=0, options={"initial_pose": (0, 0, 0),
                                           "goal_pose": (1.0, 1.0, math.pi / 2)})
    lay = env.layout
    np.testing.assert_allclose(obs[lay.error], (1, 1, math.pi / 2), rtol=1e-6)
    np.testing.assert_allclose(obs[lay.polar], (math.sqrt(2), math.pi / 4, -math.pi / 4),
                               rtol=1e-6)
    g, d = math.pi / 4, -math.pi / 4
    np.testing.assert_allclose(obs[lay.trig], (math.cos(g), math.sin(g), math.cos(d),
                                               math.sin(d), 0.0, 1.0), atol=1e-7)
    assert lay.names[:6] == ("e1", "e2", "e3", "rho", "gamma", "delta")
    np.testing.assert_allclose(polar_coordinates(info["error"]), obs[lay.polar], rtol=1e-6)
    np.testing.assert_array_equal(info["reference_velocity"], (0.0, 0.0))


def test_goals_are_drawn_relative_to_the_start_within_their_ranges():
    n = 400
    for name, dist in GOALS.items():
        venv = UnicyclePostureVectorEnv(n, goals=name, conditions="ideal")
        _, info = venv.reset(seed=1)
        rel = relative_pose(info["pose"], venv.goal_poses())
        d = np.hypot(rel[:, 0], rel[:, 1])
        assert np.all((d >= dist.distance[0] - 1e-12) & (d <= dist.distance[1] + 1e-12)), name
        if dist.distance[1] > 0:
            bearing = np.abs(np.arctan2(rel[:, 1], rel[:, 0]))
            assert np.all((bearing >= dist.bearing[0] - 1e-9)
                          & (bearing <= dist.bearing[1] + 1e-9)), name
        psi = np.abs(rel[:, 2])
        assert np.all((psi >= dist.heading[0] - 1e-12) & (psi <= dist.heading[1] + 1e-12))
    # "behind": every goal has e1 < 0 at the start; both sides and both turns occur
    venv = UnicyclePostureVectorEnv(n, goals="behind", conditions="ideal")
    _, info = venv.reset(seed=2)
    assert np.all(info["error"][:, 0] <= 1e-12)
    assert 0.3 < np.mean(info["error"][:, 1] > 0) < 0.7
    assert 0.3 < np.mean(info["error"][:, 2] > 0) < 0.7


def test_fixed_goal_and_reset_options():
    goal = (1.0, -2.0, 0.5)
    venv = UnicyclePostureVectorEnv(6, goal=goal, conditions="ideal")
    _, info = venv.reset(seed=0)
    np.testing.assert_allclose(venv.goal_poses(), np.tile(goal, (6, 1)))
    rel = relative_pose(info["pose"], venv.goal_poses())  # the start is drawn around it
    assert np.all((np.hypot(rel[:, 0], rel[:, 1]) >= 0.5) & (np.hypot(rel[:, 0], rel[:, 1])
                                                             <= 2.0))
    env = UnicyclePostureEnv(conditions="ideal")
    _, info = env.reset(seed=0, options={"initial_pose": (3, 4, 1.0)})
    rel = relative_pose(info["pose"], env.goal_pose())
    assert 0.5 <= np.hypot(rel[0], rel[1]) <= 2.0
    _, info = env.reset(seed=0, options={"goal_pose": (3, 4, 1.0)})
    np.testing.assert_allclose(env.goal_pose(), (3, 4, 1.0))
    _, info = env.reset(seed=0, options={"initial_pose": (0, 0, 0), "goal_pose": (1, 2, 3)})
    np.testing.assert_allclose(info["pose"], (0, 0, 0))
    np.testing.assert_allclose(env.goal_pose(), (1, 2, 3))
    np.testing.assert_allclose(compose(invert((1, 2, 3)), (1, 2, 3)), (0, 0, 0), atol=1e-15)


def test_success_needs_the_tolerance_held_for_the_dwell():
    # at the goal, standing still: success after exactly dwell / dt periods
    env = UnicyclePostureEnv(conditions="ideal", tolerance={"dwell": 0.25})
    env.reset(seed=0, options={"initial_pose": (0, 0, 0), "goal_pose": (0.01, 0, 0.02)})
    for k in range(1, 6):
        _, reward, term, trunc, info = env.step(np.zeros(2, np.float32))
        assert term == info["is_success"] == (k == 5) and not trunc
    assert reward == pytest.approx(5.0 - 0.01)  # bonus minus the period's cost, no progress
    assert info["reward_terms"]["success"] == 1.0
    # leaving the tolerance restarts the dwell: outside the heading tolerance, no success
    env.reset(seed=0, options={"initial_pose": (0, 0, 0), "goal_pose": (0.0, 0, 0.06)})
    for _ in range(20):
        _, _, term, _, info = env.step(np.zeros(2, np.float32))
        assert not term and not info["is_success"]


def test_reward_pays_progress_only_dithering_and_spinning_lose():
    env = UnicyclePostureEnv(conditions="ideal", dt=0.05,
                             reward={"effort_weight": 0.0, "smoothness_weight": 0.0})
    w_max = env.action_map.omega_max
    env.reset(seed=0, options={"initial_pose": (0, 0, 0), "goal_pose": (1.0, 0.5, 0.3)})
    # a full turn in place: the potential comes back, the periods cost
    n = round(2 * math.pi / (w_max * 0.05))
    a = np.array([0.0, 2 * math.pi / (n * 0.05) / w_max], np.float32)
    progress, rewards = [], []
    for _ in range(n):
        _, r, _, _, info = env.step(a)
        progress.append(info["reward_terms"]["progress"])
        rewards.append(r)
    assert abs(sum(progress)) < 1e-5 and sum(rewards) < -0.01 * n + 1e-5
    # forward and back by the same distance: no net progress
    env.reset(seed=0, options={"initial_pose": (0, 0, 0), "goal_pose": (1.0, 0.5, 0.3)})
    total = 0.0
    for sign in (1, -1):
        for _ in range(10):
            _, r, _, _, info = env.step(np.array([0.3 * sign, 0.0], np.float32))
            total += info["reward_terms"]["progress"]
    assert abs(total) < 1e-9


def test_lost_and_time_limit():
    env = UnicyclePostureEnv(conditions="ideal", goals={"distance": (1.0, 1.0)},
                             max_distance=1.5, duration=30.0)
    env.reset(seed=0, options={"initial_pose": (0, 0, 0), "goal_pose": (1.0, 0, 0)})
    for _ in range(100):
        _, _, term, trunc, info = env.step(np.array([-1.0, 0.0], np.float32))
        if term:
            break
    assert term and not trunc and not info["is_success"]
    env = UnicyclePostureEnv(conditions="ideal", duration=1.0)
    env.reset(seed=0)
    for k in range(20):
        _, _, term, trunc, _ = env.step(np.zeros(2, np.float32))
        assert trunc == (k == 19) and not term


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"goals": "nowhere"}, "goals"),
    ({"goals": {"distance": (2.0, 1.0)}}, "distance"),
    ({"goals": {"bearing": (0.0, 4.0)}}, "bearing"),
    ({"tolerance": {"position": -1.0}}, "position"),
    ({"tolerance": {"dwel": 1.0}}, "dwel"),
    ({"reward": {"time_cost": -0.1}}, "time_cost"),
    ({"duration": 0.0}, "duration"),
    ({"max_distance": 1.0}, "max_distance"),
    ({"goal": (0.0, float("nan"), 0.0)}, "goal"),
    ({"action_mode": "residual"}, "action_mode"),
    ({"trajectory": "circle"}, "trajectory"),
])
def test_invalid_configuration_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        UnicyclePostureEnv(**kwargs)


def test_rejected_resets_leave_the_generator_as_it_was():
    env, control = UnicyclePostureEnv(), UnicyclePostureEnv()
    env.reset(seed=5)
    control.reset(seed=5)
    for options in ({"goal_pose": (0, float("nan"), 0)}, {"start_pose": (0, 0, 0)},
                    {"initial_pose": (0, 0, 0), "goal_pose": (50.0, 0, 0)},
                    {"initial_pose": (0, 0)}):
        with pytest.raises(ValueError):
            env.reset(seed=99, options=options)
    np.testing.assert_array_equal(env.reset()[0], control.reset()[0])
    venv = UnicyclePostureVectorEnv(2)
    with pytest.raises(ValueError, match="goal_pose"):
        venv.reset(seed=0, options={"initial_pose": (0, 0, 0), "goal_pose": [(1, 0, 0),
                                                                              (20, 0, 0)]})


def test_goal_distribution_draws_every_quadrant():
    rel = GoalDistribution().relative(np.random.default_rng(0).random((4000, 5)))
    quadrants = {(bool(x > 0), bool(y > 0)) for x, y in rel[:, :2]}
    assert len(quadrants) == 4 and np.all(np.abs(rel[:, 2]) <= math.pi)


def test_rgb_array_rendering_shows_the_goal():
    env = UnicyclePostureEnv(render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.array([0.5, 0.2], np.float32))
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.std() > 0


def test_near_field_columns_and_precision_potential():
    env = UnicyclePostureEnv(conditions="ideal", observation={"near_field": True,
                                                              "previous_action": True},
                             reward={"precision_weight": 0.2, "effort_weight": 0.0,
                                     "smoothness_weight": 0.0})
    obs, _ = env.reset(seed=0, options={"initial_pose": (0, 0, 0), "goal_pose": (0.3, 0.4, -1.0)})
    lay = env.layout
    assert lay.names[12:] == ("near_rho", "near_e3", "prev_action_v", "prev_action_omega")
    np.testing.assert_allclose(obs[lay.near], (math.log1p(0.5 / 0.02),
                                               -math.log1p(1.0 / 0.05)), rtol=1e-6)
    assert obs in env.observation_space
    # one step: the progress is the change of the closed-form potential
    def phi(e):
        rho, turn = math.hypot(e[0], e[1]), abs(e[2])
        return -(rho + 0.5 * turn + 0.2 * (math.log1p(rho / 0.02) + math.log1p(turn / 0.05)))

    _, info0 = env.reset(seed=0, options={"initial_pose": (0, 0, 0),
                                          "goal_pose": (0.3, 0.4, -1.0)})
    _, reward, _, _, info1 = env.step(np.array([0.4, -0.3], np.float32))
    assert info1["reward_terms"]["progress"] == pytest.approx(
        phi(info1["error"]) - phi(info0["error"]), rel=1e-9)
    assert reward == pytest.approx(info1["reward_terms"]["progress"] - 0.01)
