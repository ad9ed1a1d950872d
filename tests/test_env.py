"""The single env: API conformance, determinism, info, bad input, rendering."""

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from wmr_gym import ENV_ID, UnicycleTrackingEnv

OPTS = [
    {},
    {"conditions": "ideal", "trajectory": "circle"},
    {"conditions": "harsh", "trajectory": "figure_eight", "action_mode": "residual",
     "observation": {"preview_steps": 3, "previous_action": True}},
]


@pytest.mark.parametrize("opts", OPTS)
def test_gymnasium_check_env_is_silent(opts):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(ENV_ID, **opts).unwrapped, skip_render_check=True)


@pytest.mark.parametrize("opts", OPTS)
def test_sb3_check_env_is_silent(opts):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_checker.check_env(UnicycleTrackingEnv(**opts), warn=True)


def test_make_without_import_and_passive_checker_silent():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make("wmr_gym:wmr_gym/UnicycleTracking-v0")
        env.reset(seed=0)
        for _ in range(5):
            env.step(env.action_space.sample())


def rollout(env, seed, n=60):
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
    env = gym.make(ENV_ID)
    a = rollout(env, 3)
    b = rollout(env, 3)
    c = rollout(env, 4)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[1], c[1])
    env2 = pickle.loads(pickle.dumps(env))
    for x, y in zip(rollout(env2, 3), a, strict=True):
        np.testing.assert_array_equal(x, y)


def test_info_contents_and_initial_pose():
    env = UnicycleTrackingEnv(trajectory="line", conditions="ideal")
    obs, info = env.reset(seed=0, options={"initial_pose": (0.0, -0.5, 0.0)})
    for key in ("pose", "reference_pose", "reference_velocity", "command", "error",
                "measured_pose", "velocity", "reward_terms", "time"):
        assert key in info
    np.testing.assert_allclose(info["pose"], [0, -0.5, 0])
    np.testing.assert_allclose(info["error"], [0, 0.5, 0], atol=1e-12)
    np.testing.assert_allclose(obs[env.layout.error], [0, 0.5, 0], atol=1e-7)
    np.testing.assert_allclose(obs[env.layout.feedforward], [0.5, 0.0], atol=1e-7)
    obs, r, term, trunc, info = env.step(env.command_to_action([0.5, 0.0]))
    np.testing.assert_allclose(info["command"], [0.5, 0.0], atol=1e-6)
    np.testing.assert_allclose(info["pose"], [0.025, -0.5, 0.0], atol=1e-6)
    assert 0.0 <= r <= 1.0 and set(info["reward_terms"]) == {"tracking", "heading", "effort",
                                                              "smoothness"}


def test_action_conversion_both_ways():
    env = UnicycleTrackingEnv(trajectory="circle", action_mode="residual")
    env.reset(seed=0)
    cmd = np.array([0.6, 0.1])
    np.testing.assert_allclose(env.action_to_command(env.command_to_action(cmd)), cmd, atol=1e-6)
    env = UnicycleTrackingEnv(trajectory="circle")
    env.reset(seed=0)
    np.testing.assert_allclose(env.action_to_command([1.0, -1.0]),
                               [env.action_map.v_max, -env.action_map.omega_max])


def test_requested_command_is_before_the_limits():
    from wmr_gym.robot.actions import ActionMap

    amap = ActionMap(v_max=1.0, omega_max=2.0, mode="residual", residual_scale=0.5)
    ff = np.array([[0.9, 1.5], [0.2, 0.0]])
    a = np.array([[1.0, 1.0], [-3.0, 0.5]])  # the second action's v is clipped to -1
    # residual: (v_d, omega_d) + 0.5 a (v_max, omega_max), outside the box for the first row
    np.testing.assert_allclose(amap.request(a, ff), [[1.4, 2.5], [-0.3, 0.5]])
    # to_command scales the first into the box with the curvature kept: v limits it,
    # the factor 1 / 1.4 (omega 2.5 / 1.4 = 1.79 is then inside)
    np.testing.assert_allclose(amap.to_command(a, ff), [[1.0, 2.5 / 1.4], [-0.3, 0.5]])
    absolute = ActionMap(v_max=1.0, omega_max=2.0)
    np.testing.assert_allclose(absolute.request([[0.5, -2.0]], ff[:1]), [[0.5, -2.0]])


def test_truncation_at_reference_end_and_termination_when_lost():
    env = UnicycleTrackingEnv(trajectory="line", conditions="ideal",
                              trajectory_kwargs={"duration": 2.0})
    env.reset(seed=0)
    for k in range(40):
        _, _, term, trunc, _ = env.step(env.command_to_action([0.5, 0.0]))
        assert not term
        assert trunc == (k == 39)
    env = UnicycleTrackingEnv(trajectory="line", conditions="ideal", max_position_error=1.0)
    env.reset(seed=0)
    for _ in range(200):
        _, r, term, _, info = env.step(np.array([-1.0, 0.0], np.float32))  # drive away
        if term:
            break
    assert term and np.hypot(*info["error"][:2]) > 1.0


def test_bad_actions_leave_state_untouched():
    env = UnicycleTrackingEnv()
    env.reset(seed=0)
    before = env.sim.pose.copy(), env.sim.k.copy()
    for bad in ([np.nan, 0.0], [0.0, np.inf], [1.0], [[1.0, 2.0]] * 2):
        with pytest.raises(ValueError, match="action"):
            env.step(np.array(bad, dtype=np.float32))
    np.testing.assert_array_equal(env.sim.pose, before[0])
    np.testing.assert_array_equal(env.sim.k, before[1])
    _, _, _, _, info = env.step(np.array([5.0, -7.0], np.float32))  # clipped, not an error
    assert abs(info["command"][0]) <= env.action_map.v_max + 1e-12


@pytest.mark.parametrize("kwargs, field", [
    ({"dt": 0.0}, "dt"), ({"dt": -1}, "dt"), ({"v_max": -1.0}, "v_max"),
    ({"omega_max": 0}, "omega_max"), ({"foo": 1}, "foo"), ({"trajectory": "zigzag"}, "trajectory"),
    ({"conditions": {"lag_tau": -0.1}}, "lag_tau"), ({"conditions": {"bogus": 1}}, "bogus"),
    ({"conditions": "stormy"}, "conditions"),
    ({"robot": {"preset": "pioneer3dx", "wheel_radius": 0}}, "wheel_radius"),
    ({"robot": {"name": "mine", "v_max": 1.0}}, "missing field"),
    ({"action_mode": "delta"}, "action_mode"),
    ({"conditions": {"delay_steps": 1.5}}, "delay_steps"),
    ({"initial_error": {"position_min": 2, "position_max": 1}}, "position_min"),
    ({"observation": {"preview_steps": -1}}, "preview_steps"),
    ({"reward": {"heading_weight": 2}}, "heading_weight"),
    ({"trajectory_kwargs": {"radius": -2}, "trajectory": "circle"}, "radius"),
    ({"render_mode": "ascii"}, "render_mode"),
])
def test_invalid_configuration_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        gym.make(ENV_ID, **kwargs)


def test_infeasible_reference_warns_with_numbers():
    with pytest.warns(UserWarning, match="above the limit"):
        UnicycleTrackingEnv(trajectory="circle", robot="turtlebot3_burger",
                            trajectory_kwargs={"speed": 0.5})


def test_csv_trajectory_path(tmp_path):
    t = np.linspace(0, 10, 51)
    path = tmp_path / "lap.csv"
    np.savetxt(path, np.c_[t, 0.3 * t, 0.5 * np.sin(0.3 * t)], delimiter=",", header="t,x,y",
               comments="")
    env = gym.make(ENV_ID, trajectory=str(path), conditions="ideal")
    env.reset(seed=0)
    assert env.unwrapped.sim.n_steps == 200


def test_rgb_array_rendering():
    env = gym.make(ENV_ID, render_mode="rgb_array", trajectory="square")
    env.reset(seed=0)
    env.unwrapped.render_point_b = 0.2
    for _ in range(3):
        env.step(env.action_space.sample())
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 5  # something drawn
    env.close()


def test_env_kernel_lands_on_the_closed_form_circle():
    # the fused kernel turns the heading by rotations; the pose must still be exact
    env = UnicycleTrackingEnv(trajectory="circle", conditions="ideal", max_position_error=1e3)
    env.reset(seed=0, options={"initial_pose": (1.0, -2.0, 0.3)})
    v, w, dt = 0.2, 0.5, env.dt
    action = env.command_to_action([v, w])
    cmd = env.action_to_command(action)  # float32 action: the command actually applied
    v, w = float(cmd[0]), float(cmd[1])
    for _ in range(300):
        *_, info = env.step(action)
    theta = 0.3 + w * 300 * dt
    x = 1.0 + v / w * (np.sin(theta) - np.sin(0.3))
    y = -2.0 - v / w * (np.cos(theta) - np.cos(0.3))
    np.testing.assert_allclose(info["pose"], [x, y, theta], atol=1e-9)


def test_carried_heading_vector_stays_the_cosine_and_sine_of_the_heading():
    # the kernel carries (cos theta, sin theta) from step to step instead of new trig calls
    env = UnicycleTrackingEnv(conditions="harsh", max_position_error=1e3,
                              trajectory_kwargs={"duration": 120.0})
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    for _ in range(2000):  # 4 substeps each: 8000 turns of the vector
        *_, term, trunc, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        assert not (term or trunc)
    c, s = env.sim.heading[0]
    theta = env.sim.pose[0, 2]
    assert abs(c * c + s * s - 1.0) < 1e-15
    np.testing.assert_allclose([c, s], [np.cos(theta), np.sin(theta)], atol=1e-12)


@pytest.mark.parametrize("scale", [2.0, 0.5])
def test_reward_is_its_closed_form_with_the_smoothness_scale(scale):
    """r = exp(-|e_p| / sigma_p) (1 - w_h + w_h (1 + cos e3) / 2)
    (1 - w_e min(1, |du_ff|^2) - w_s min(1, |du|^2 / s_s^2)), limits-normalized."""
    reward = {"smoothness_weight": 0.5, "smoothness_scale": scale}
    env = UnicycleTrackingEnv(trajectory="line", conditions="ideal", reward=reward)
    env.reset(seed=0, options={"initial_pose": (0.0, -0.3, 0.2)})
    limits = np.array([env.action_map.v_max, env.action_map.omega_max])
    _, _, _, _, info = env.step(env.command_to_action([0.5, 0.0]))
    before = info["command"]
    _, r, _, _, info = env.step(env.command_to_action([0.8, 0.6]))
    du = (info["command"] - before) / limits
    dff = (info["command"] - info["reference_velocity"]) / limits
    smooth = min(1.0, float(du @ du) / scale**2)
    e1, e2, e3 = info["error"]
    expected = (np.exp(-np.hypot(e1, e2) / 0.5) * (0.7 + 0.3 * (1 + np.cos(e3)) / 2)
                * (1 - 0.05 * min(1.0, float(dff @ dff)) - 0.5 * smooth))
    assert info["reward_terms"]["smoothness"] == pytest.approx(smooth, rel=1e-9)
    assert r == pytest.approx(expected, rel=1e-9)


def test_a_bad_smoothness_scale_is_named():
    with pytest.raises(ValueError, match="smoothness_scale"):
        UnicycleTrackingEnv(reward={"smoothness_scale": 0.0})
