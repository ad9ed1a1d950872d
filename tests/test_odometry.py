"""Wheel-odometry drift (wmr_gym.robot.odometry) against its closed forms, through the env."""

import numpy as np
import pytest

from wmr_gym import UnicyclePostureEnv, UnicycleTrackingEnv, UnicycleTrackingVectorEnv
from wmr_gym.robot.conditions import CONDITIONS, Conditions

DT = 0.05


def _drive(scale, drift, action, steps=40, seed=3):
    """True and measured poses ``(steps + 1, 3)`` of an ideal robot under a constant
    action, and the episode's odometry errors ``(epsilon, r)``."""
    env = UnicycleTrackingEnv(trajectory="line", dt=DT, max_position_error=1e3,
                              conditions={"preset": "ideal", "odometry_scale": scale,
                                          "odometry_drift": drift})
    _, info = env.reset(seed=seed)
    true, meas = [info["pose"]], [info["measured_pose"]]
    for _ in range(steps):
        _, _, terminated, truncated, info = env.step(np.asarray(action, np.float32))
        assert not (terminated or truncated)
        true.append(info["pose"])
        meas.append(info["measured_pose"])
    return np.array(true), np.array(meas), env.unwrapped.sim.odometry[0, 5:].copy()


def test_off_in_every_preset_and_the_measured_pose_is_the_true_one():
    for name, preset in CONDITIONS.items():
        assert preset.odometry_scale == 0.0 and preset.odometry_drift == 0.0, name
    true, meas, errors = _drive(0.0, 0.0, (0.6, 0.4))
    np.testing.assert_array_equal(true, meas)
    assert np.all(errors == 0.0)


def test_a_scale_error_scales_the_path_from_the_start():
    true, meas, (epsilon, rate) = _drive(0.05, 0.0, (0.6, 0.4))
    assert rate == 0.0 and epsilon != 0.0
    p0 = true[0, :2]
    np.testing.assert_allclose(meas[:, :2], p0 + (1 + epsilon) * (true[:, :2] - p0),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(meas[:, 2], true[:, 2], rtol=0, atol=1e-12)


def test_a_heading_bias_grows_linearly_turning_in_place():
    true, meas, (epsilon, rate) = _drive(0.0, 0.02, (0.0, 0.5))
    assert epsilon == 0.0 and rate != 0.0
    t = DT * np.arange(true.shape[0])
    np.testing.assert_allclose(meas[:, 2], true[:, 2] + rate * t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(meas[:, :2], true[:, :2], rtol=0, atol=1e-12)


def test_driving_straight_with_a_heading_bias_bends_the_estimate_on_an_arc():
    """``p_k = p0 + d sum_{j<k} (cos, sin)(theta0 + j a)`` with ``a = r dt``: a chord sum."""
    true, meas, (_, rate) = _drive(0.0, 0.05, (0.6, 0.0))
    d = np.hypot(*(true[1, :2] - true[0, :2]))  # the distance of one period
    theta0, a = true[0, 2], rate * DT
    k = np.arange(true.shape[0])
    chord = d * np.sin(k * a / 2) / np.sin(a / 2)
    mid = theta0 + (k - 1) * a / 2
    expected = true[0, :2] + chord[:, None] * np.stack([np.cos(mid), np.sin(mid)], axis=-1)
    np.testing.assert_allclose(meas[:, :2], expected, rtol=0, atol=1e-10)
    np.testing.assert_allclose(true[:, 2], theta0, rtol=0, atol=0)  # the robot drove straight


def test_the_errors_are_drawn_per_episode_with_the_stated_spread():
    venv = UnicycleTrackingVectorEnv(4000, conditions={"preset": "ideal",
                                                       "odometry_scale": 0.05,
                                                       "odometry_drift": 0.01})
    venv.reset(seed=11)
    errors = venv.unwrapped.sim.odometry[:, 5:].copy()
    np.testing.assert_allclose(errors.std(axis=0), (0.05, 0.01), rtol=0.06)
    np.testing.assert_allclose(errors.mean(axis=0), 0.0, atol=0.004)
    assert np.abs(errors).max(axis=0).tolist() <= [0.05 * 3.47, 0.01 * 3.47]
    venv.reset(seed=11)
    np.testing.assert_array_equal(venv.unwrapped.sim.odometry[:, 5:], errors)  # the seed's
    single = UnicycleTrackingEnv(conditions={"preset": "ideal", "odometry_scale": 0.05,
                                             "odometry_drift": 0.01})
    single.reset(seed=11)
    np.testing.assert_array_equal(single.unwrapped.sim.odometry[0, 5:], errors[0])


def test_the_posture_task_measures_through_the_odometry_too():
    env = UnicyclePostureEnv(conditions={"preset": "ideal", "odometry_drift": 0.05})
    _, info = env.reset(seed=2)
    np.testing.assert_array_equal(info["pose"], info["measured_pose"])
    for _ in range(20):
        _, _, terminated, truncated, info = env.step(np.array([0.0, 0.8], np.float32))
    assert abs(info["measured_pose"][2] - info["pose"][2]) > 1e-4


@pytest.mark.parametrize("field, value", [("odometry_scale", -0.1), ("odometry_scale", 0.5),
                                          ("odometry_drift", float("nan")),
                                          ("odometry_drift", 1.0)])
def test_bad_odometry_values_are_refused_naming_the_field(field, value):
    with pytest.raises(ValueError, match=f"Conditions.{field}"):
        Conditions(**{field: value})
