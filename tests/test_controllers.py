"""The analytical trackers against theory (docs/math.md §4–6)."""

import numpy as np
import pytest

from wmr_gym import UnicycleTrackingEnv
from wmr_gym.controllers import (
    BASELINES,
    FeedforwardController,
    LinearizedController,
    NonlinearController,
    PointBController,
)
from wmr_gym.robot.kinematics import point_b

FREE = {"conditions": "ideal", "v_max": 50.0, "omega_max": 50.0, "warn_infeasible": False}


def run(controller_cls, gains, pose, steps, **opts):
    env = UnicycleTrackingEnv(**{**FREE, **opts})
    ctrl = controller_cls.for_env(env, **gains)
    obs, info = env.reset(seed=0, options={"initial_pose": pose})
    infos = [info]
    for _ in range(steps):
        action, _ = ctrl.predict(obs)
        obs, _, term, trunc, info = env.step(action)
        infos.append(info)
        if term or trunc:
            break
    return env, ctrl, infos


def errors(infos):
    return np.array([i["error"] for i in infos])


@pytest.mark.parametrize("trajectory, kwargs", [("circle", {"radius": 2.0, "speed": 1.0}),
                                                ("line", {"speed": 1.0})])
def test_linearized_decay_rate_is_zeta_a(trajectory, kwargs):
    zeta, a, dt = 0.5, 2.0, 0.005
    ref_start = (0.0, 0.0, 0.0)
    env, _, infos = run(LinearizedController, {"zeta": zeta, "a": a},
                        (ref_start[0] + 0.01, ref_start[1] - 0.03, 0.02), 2400,
                        trajectory=trajectory, dt=dt, trajectory_kwargs=kwargs)
    e = np.linalg.norm(errors(infos), axis=1)
    period = 2 * np.pi / (a * np.sqrt(1 - zeta**2))  # of the dominant pole pair
    lag = int(round(period / dt))
    t0 = int(round(3.0 / dt))  # the -2 zeta a mode has died
    rates = -np.log(e[t0 + lag:t0 + 2 * lag] / e[t0:t0 + lag]) / (lag * dt)
    assert np.median(rates) == pytest.approx(zeta * a, rel=0.05)


def test_nonlinear_lyapunov_never_increases_and_converges():
    b, zeta, dt = 2.0, 0.7, 0.002
    for reverse in (False, True):
        for pose in [(1.5, -1.0, 3.0), (-2.0, 1.0, -3.1), (0.5, 2.0, 1.5)]:
            _, _, infos = run(NonlinearController, {"b": b, "zeta": zeta}, pose, 12000,
                              trajectory="circle", dt=dt, initial_error="none",
                              trajectory_kwargs={"radius": 3.0, "speed": 0.8,
                                                 "reverse": reverse, "duration": 24.0},
                              max_position_error=50.0)
            e = errors(infos)
            V = 0.5 * b * (e[:, 0] ** 2 + e[:, 1] ** 2) + 0.5 * e[:, 2] ** 2
            assert np.max(np.diff(V)) <= 1e-5 * V[0], (reverse, pose)
            assert np.linalg.norm(e[-1]) < 1e-3 * np.linalg.norm(e[0]), (reverse, pose)


def test_point_b_error_components_decay_exponentially():
    k, b, dt = 1.5, 0.3, 0.002
    env, ctrl, infos = run(PointBController, {"b": b, "k1": k, "k2": k}, (0.4, -0.3, 0.8), 2000,
                           trajectory="circle", dt=dt, trajectory_kwargs={"speed": 0.5})
    pose = np.array([i["pose"] for i in infos])
    ref = np.array([i["reference_pose"] for i in infos])
    err = point_b(ref, b) - point_b(pose, b)  # world-frame B error
    t = dt * np.arange(len(infos))
    for j in range(2):
        np.testing.assert_allclose(err[:, j], err[0, j] * np.exp(-k * t), atol=2e-4)


def test_point_b_tracks_square_corners():
    b = 0.2
    env, ctrl, infos = run(PointBController, {"b": b, "k1": 3.0, "k2": 3.0,
                                              "reference": "point"},
                           (-0.3, 0.2, 0.3), 2000, trajectory="square", dt=0.01,
                           trajectory_kwargs={"side": 2.0, "speed": 0.5})
    pose = np.array([i["pose"] for i in infos])
    ref = np.array([i["reference_pose"] for i in infos])
    err = np.linalg.norm(ref[:, :2] - point_b(pose, b), axis=1)
    assert err[300:].max() < 0.01  # B on the square, corners included (>= 4 corners)
    heading_steps = np.count_nonzero(np.isclose(np.diff(ref[:, 2]), np.pi / 2))
    assert heading_steps >= 4
    assert ctrl.tracked_point_offset == b


def test_far_start_linearized_degrades_where_nonlinear_converges():
    # figure-eight whose omega_d approaches a: the linear design is only local
    pose = (2.0, 2.0, -2.5)
    opts = dict(trajectory="figure_eight", dt=0.02, trajectory_kwargs={"speed": 0.8,
                                                                       "size": 1.0})
    _, _, lin = run(LinearizedController, {"a": 1.0}, pose, 1000, **opts)
    _, _, non = run(NonlinearController, {}, pose, 1000, **opts)
    e_lin = np.linalg.norm(errors(lin)[:, :2], axis=1)
    e_non = np.linalg.norm(errors(non)[:, :2], axis=1)
    assert e_non[-1] < 0.01
    assert e_lin.sum() > 2 * e_non.sum()  # integral of the error
    assert e_lin[-1] > 5 * e_non[-1]


def test_stop_and_go_linearized_gain_is_bounded_not_nan():
    env, ctrl, infos = run(LinearizedController, {}, (0.1, -0.1, 0.1), 400,
                           trajectory="stop_and_go", dt=0.05)
    cmd = np.array([i["command"] for i in infos])
    assert np.all(np.isfinite(cmd))
    obs = np.zeros(env.layout.size)
    obs[1] = 0.1  # e2 at a stop: k2 = a^2 / v_min, finite
    v, w = ctrl.command(obs)
    assert w == pytest.approx(ctrl.a**2 / ctrl.v_min * 0.1)
    sched = LinearizedController.for_env(env, scheduled=True)
    assert sched.command(obs)[1] == 0.0  # k2 = b |v_d| vanishes at the stop


def test_open_loop_drifts_under_slip_and_noise_feedback_does_not():
    opts = dict(trajectory="circle", conditions="realistic", initial_error="none")
    _, _, ff = run(FeedforwardController, {}, (0.0, 0.0, 0.0), 400, **opts)
    _, _, fb = run(NonlinearController, {}, (0.0, 0.0, 0.0), 400, **opts)
    e_ff = np.linalg.norm(errors(ff)[:, :2], axis=1)
    e_fb = np.linalg.norm(errors(fb)[:, :2], axis=1)
    assert e_ff[-1] > 0.3 and e_ff[-1] > 10 * np.median(e_fb)


@pytest.mark.parametrize("name", sorted(n for n, law in BASELINES.items() if not law.predictive))
@pytest.mark.parametrize("mode", ["absolute", "residual"])
def test_zero_error_returns_feedforward(name, mode):
    """Every law at e = 0 (MPC: tests/test_mpc.py, on a reference it can follow)."""
    env = UnicycleTrackingEnv(trajectory="circle", action_mode=mode)
    ctrl = BASELINES[name].for_env(env)
    obs = np.zeros((4, env.layout.size))
    obs[:, 3:5] = [[0.5, 0.2], [0.3, -0.4], [-0.4, 0.1], [0.8, 0.0]]
    if name == "point_b":
        ctrl = BASELINES[name].for_env(env, reference="shifted")
    np.testing.assert_allclose(ctrl.command(obs), obs[:, 3:5], atol=1e-12)
    actions, state = ctrl.predict(obs)
    assert state is None and actions.shape == (4, 2) and actions.dtype == np.float32
    np.testing.assert_allclose(env.action_map.to_command(actions, obs[:, 3:5]), obs[:, 3:5],
                               atol=1e-6)


def test_bad_gains_and_observations():
    env = UnicycleTrackingEnv()
    with pytest.raises(ValueError, match="zeta"):
        LinearizedController.for_env(env, zeta=1.5)
    with pytest.raises(ValueError, match="b"):
        PointBController.for_env(env, b=0.0)
    with pytest.raises(ValueError, match="entries"):
        NonlinearController.for_env(env).predict(np.zeros(3))
    with pytest.raises(ValueError, match="wmr_gym env"):
        NonlinearController.for_env(object())


def test_works_with_sb3_evaluate_policy():
    evaluation = pytest.importorskip("stable_baselines3.common.evaluation")
    env = UnicycleTrackingEnv(trajectory="circle", trajectory_kwargs={"duration": 5.0})
    mean, _ = evaluation.evaluate_policy(NonlinearController.for_env(env), env, n_eval_episodes=2)
    assert mean > 0.8 * 100  # reward per step near 1 over 100 steps
