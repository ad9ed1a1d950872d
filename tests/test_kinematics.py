"""Exact ZOH integration, wrapping, body-frame error and saturation vs closed forms."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wmr_gym.robot.kinematics import (
    body_velocity,
    point_b,
    saturate_velocity,
    saturation_factor,
    tracking_error,
    unicycle_step,
    wheel_speeds,
    wrap_angle,
)


def test_constant_inputs_land_on_closed_form_circle():
    v, w, dt, n = 0.8, 0.6, 0.05, 2000
    pose = np.array([1.0, -2.0, 0.3])
    for _ in range(n):
        pose = unicycle_step(pose, v, w, dt)
    t = n * dt
    theta = 0.3 + w * t
    r = v / w
    x = 1.0 + r * (np.sin(theta) - np.sin(0.3))
    y = -2.0 - r * (np.cos(theta) - np.cos(0.3))
    np.testing.assert_allclose(pose, [x, y, theta], atol=1e-9)


@pytest.mark.parametrize("w", [0.0, 1e-7, -3e-6])
def test_straight_line_and_tiny_turn_rates(w):
    v, dt, n = 1.3, 0.1, 500
    pose = np.zeros(3)
    for _ in range(n):
        pose = unicycle_step(pose, v, w, dt)
    t = n * dt
    if w == 0.0:
        np.testing.assert_allclose(pose, [v * t, 0.0, 0.0], atol=1e-9)
    else:
        theta = w * t
        np.testing.assert_allclose(pose, [v / w * np.sin(theta), v / w * (1 - np.cos(theta)),
                                          theta], atol=1e-9)


@pytest.mark.parametrize("w", [0.4999, 0.5001, 3e-5, -0.3, 2.5])
def test_series_branch_matches_closed_form(w):
    # both sides of the |omega T / 2| = 0.25 switch to the series agree with the arc's
    # closed form
    th = 0.2
    out = unicycle_step([0, 0, th], 1.0, w, 1.0)
    exact = [(np.sin(th + w) - np.sin(th)) / w, -(np.cos(th + w) - np.cos(th)) / w, th + w]
    np.testing.assert_allclose(out, exact, atol=1e-11)


def test_step_broadcasts_over_batch():
    poses = np.zeros((4, 5, 3))
    out = unicycle_step(poses, np.linspace(0, 1, 5), 0.0, 2.0)
    assert out.shape == (4, 5, 3)
    np.testing.assert_allclose(out[2, :, 0], 2 * np.linspace(0, 1, 5))


def test_wrap_angle_range_and_equivalence():
    a = np.linspace(-20, 20, 4001)
    w = wrap_angle(a)
    assert np.all(w > -np.pi) and np.all(w <= np.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)
    assert wrap_angle(-np.pi) == pytest.approx(np.pi)


def test_error_heading_is_wrapped_like_atan2_at_and_past_the_branch_cut():
    # e3 comes from the compiled scalar wrap (fast path inside (-pi, pi], no fmod outside)
    k = np.arange(-40, 41)
    theta_d = np.concatenate([k * np.pi, np.nextafter(k * np.pi, np.inf),
                              np.nextafter(k * np.pi, -np.inf), np.linspace(-1e3, 1e3, 20001)])
    zero = np.zeros_like(theta_d)
    e3 = tracking_error(np.stack([zero, zero, zero], -1),
                        np.stack([zero, zero, theta_d], -1))[:, 2]
    assert np.all(e3 > -np.pi) and np.all(e3 <= np.pi)
    np.testing.assert_allclose(np.cos(e3), np.cos(theta_d), atol=1e-12)
    np.testing.assert_allclose(np.sin(e3), np.sin(theta_d), atol=1e-12)
    inside = np.abs(theta_d) < 3.0
    np.testing.assert_array_equal(e3[inside], theta_d[inside])  # returned as they are


def test_tracking_error_is_body_frame():
    # robot at origin facing +y; reference 1 m ahead (+y) and 2 m to the right (+x)
    e = tracking_error([0, 0, np.pi / 2], [2.0, 1.0, np.pi / 2 + 0.1])
    np.testing.assert_allclose(e, [1.0, -2.0, 0.1], atol=1e-12)
    # e3 is wrapped, no 2 pi spins
    e = tracking_error([0, 0, 3.0], [0, 0, -3.0])
    assert e[2] == pytest.approx(2 * np.pi - 6.0)


def test_wheel_speed_roundtrip_and_point_b():
    ws = wheel_speeds(0.5, 1.0, 0.05, 0.3)
    np.testing.assert_allclose(ws, [(0.5 + 0.15) / 0.05, (0.5 - 0.15) / 0.05])
    np.testing.assert_allclose(body_velocity(ws, 0.05, 0.3), [0.5, 1.0])
    np.testing.assert_allclose(point_b([1, 1, np.pi / 2], 0.2), [1.0, 1.2], atol=1e-12)


def test_saturation_keeps_curvature_and_reaches_the_diamond():
    v, w = np.array([2.0, 0.1, -1.0]), np.array([1.0, 8.0, -4.0])
    out = saturate_velocity(v, w, 1.5, 3.0, 1.0, 0.4)
    np.testing.assert_allclose(out[:, 1] / out[:, 0], w / v)  # same curvature
    assert np.all(np.abs(out[:, 0]) <= 1.5 + 1e-12) and np.all(np.abs(out[:, 1]) <= 3 + 1e-12)
    rim = np.abs(out[:, 0]) + 0.2 * np.abs(out[:, 1])
    assert np.all(rim <= 1.0 + 1e-12)
    # the binding constraint is met with equality
    assert np.all(np.isclose(rim, 1.0) | np.isclose(np.abs(out[:, 1]), 3.0)
                  | np.isclose(np.abs(out[:, 0]), 1.5))
    assert saturation_factor(0.1, 0.1, 1.0, 1.0, 1.0, 0.3) == 1.0


@settings(max_examples=300, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_wrap_angle_wraps_every_finite_float_into_range(angle):
    w = float(wrap_angle(angle))
    assert -np.pi < w <= np.pi
    # the same direction as the angle (math's sine and cosine reduce exactly)
    assert abs(np.sin(w) - math.sin(angle)) < 1e-9 and abs(np.cos(w) - math.cos(angle)) < 1e-9


def test_wrap_angle_of_huge_and_non_finite_angles():
    w = wrap_angle([1e17, 1e18, 1e20, -1e20, 1e300, -np.inf, np.nan])
    assert np.all((-np.pi < w[:5]) & (w[:5] <= np.pi)) and np.isnan(w[5:]).all()
    assert w[2] == -w[3]  # odd
