"""Nonlinear MPC tracking: exact on references it can follow, inside its limits,
deterministic, and the IPOPT reference agrees with the real-time path."""

import importlib.util

import numpy as np
import pytest

from wmr_gym.controllers import LinearizedController
from wmr_gym.controllers.mpc import NMPCTracker, constraint_rows
from wmr_gym.envs.vector_env import UnicycleTrackingVectorEnv
from wmr_gym.evaluation import Scenario, run_episodes
from wmr_gym.evaluation.scenarios import caveats_suite

HAS_CASADI = importlib.util.find_spec("casadi") is not None


def _env(n=4, trajectory="circle", conditions="ideal", initial_error="small", **kw):
    return UnicycleTrackingVectorEnv(n, trajectory=trajectory, conditions=conditions,
                                     initial_error=initial_error,
                                     **NMPCTracker.policy_env_kwargs(), **kw)


def _rollout(env, policy, seed=0, steps=None):
    obs, info = env.reset(seed=seed)
    actions, errors, plans, commands = [], [], [], []
    for _ in range(steps or int(env.sim.n_steps) - 1):
        action = policy.predict(obs)[0]
        actions.append(action.copy())
        plans.append(policy._plans.copy())
        obs, _, _, _, info = env.step(action)
        errors.append(np.hypot(info["error"][:, 0], info["error"][:, 1]))
        commands.append(info["command"].copy())
    return np.array(actions), np.array(errors), np.array(plans), np.array(commands)


def test_ideal_tracking_of_a_circle_drives_the_error_below_a_micrometre():
    env = _env()
    _, errors, _, _ = _rollout(env, NMPCTracker.for_env(env))
    assert errors[-100:].max() < 1e-6
    assert errors[0].max() > 1e-2  # it started off the reference


def test_on_a_reference_it_can_follow_the_input_is_the_feedforward():
    """To the observation's precision: float32 poses (6e-8 m near 1 m) differenced
    over one period (0.05 s) give the reference's inputs to about 1e-6."""
    env = _env(initial_error="none")
    policy = NMPCTracker.for_env(env)
    obs, info = env.reset(seed=0)
    for _ in range(20):
        command = policy.command(obs)
        np.testing.assert_allclose(command, info["reference_velocity"], rtol=0, atol=3e-6)
        obs, _, _, _, info = env.step(policy.action_map.to_action(command, command))


@pytest.mark.parametrize("conditions", ["realistic", "harsh"])
def test_planned_inputs_never_leave_the_limits(conditions):
    env = _env(trajectory="figure_eight", conditions=conditions, initial_error="large")
    policy = NMPCTracker.for_env(env)
    assert policy.diamond is not None and policy.rate is not None
    _, _, plans, commands = _rollout(env, policy, steps=200)
    index, coef, bound, rate_rows = constraint_rows(
        policy.horizon, policy.action_map.v_max, policy.action_map.omega_max,
        policy.diamond, policy.rate)
    u = plans.reshape(-1, 2 * policy.horizon)
    rows = coef[:, 0] * u[:, index[:, 0]] + coef[:, 1] * u[:, index[:, 1]]
    assert np.all(rows[:, rate_rows:] <= bound[rate_rows:] + 1e-8)  # box, diamond, later rates
    first = plans[:, :, :2]
    steps = np.abs(np.diff(first, axis=0))  # applied inputs change within the rate limits
    assert np.all(steps <= np.array(policy.rate) + 1e-8)
    assert policy.failures.sum() == 0


def test_two_runs_give_the_same_actions_bit_for_bit():
    runs = []
    for _ in range(2):
        env = _env(trajectory="figure_eight", conditions="harsh", initial_error="large")
        runs.append(_rollout(env, NMPCTracker.for_env(env), steps=120)[0])
    assert runs[0].tobytes() == runs[1].tobytes()


def test_it_converges_from_far_where_the_linearized_law_degrades():
    """The caveats' far start (2-2.5 m, heading within 3 rad, a = 1): the
    linearized law never converges there (final errors of 1-9 cm); MPC does."""
    far = next(s for s in caveats_suite() if s.name == "far_start")
    scenario = Scenario("far", far.trajectory, far.conditions, far.initial_error,
                        episodes=6, trajectory_kwargs=far.trajectory_kwargs,
                        v_max=far.v_max, omega_max=far.omega_max)

    def mpc(env, sc):
        return NMPCTracker.for_env(env)
    mpc.env_kwargs = NMPCTracker.policy_env_kwargs()

    ours, _ = run_episodes(mpc, scenario)
    linear, _ = run_episodes(lambda env, sc: LinearizedController.for_env(env, a=1.0), scenario)
    ours_rmse = np.median([m["position_rmse"] for m in ours])
    linear_rmse = np.median([m["position_rmse"] for m in linear])
    assert ours_rmse < 0.6 * linear_rmse
    assert max(m["final_error"] for m in ours) < 1e-3
    assert all(np.isfinite(m["convergence_time"]) for m in ours)
    assert sum(np.isinf(m["convergence_time"]) for m in linear) >= len(linear) // 2


def test_a_failed_solve_applies_the_shifted_plan_inside_the_limits():
    env = _env(conditions="realistic")
    policy = NMPCTracker.for_env(env)
    obs, _ = env.reset(seed=0)
    policy.predict(obs)
    policy._last[:] = [50.0, 50.0]  # a previous input no rate limit can leave: infeasible
    command = policy.command(obs)
    assert np.all(policy.failures == 1)
    assert np.all(np.abs(command) <= policy._limits + 1e-12)


def test_episode_start_forgets_a_rows_plan():
    env = _env(n=2)
    policy = NMPCTracker.for_env(env)
    obs, _ = env.reset(seed=0)
    first = policy.predict(obs)[0]
    policy.predict(obs)
    again = policy.predict(obs, episode_start=np.array([True, True]))[0]
    np.testing.assert_array_equal(again, first)


@pytest.mark.parametrize("kwargs, match", [
    ({"horizon": 40}, "needs observation.preview_steps >= 40"),
    ({"horizon": 0}, "horizon: must be a whole number"),
    ({"solver": "acados"}, "solver: must be one of"),
    ({"q_p": -1.0}, "q_p"),
])
def test_bad_settings_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        NMPCTracker.for_env(_env(), **kwargs)


@pytest.mark.skipif(not HAS_CASADI, reason="needs the mpc extra (casadi)")
def test_the_ipopt_reference_agrees_with_the_real_time_iteration():
    env = _env(n=2, trajectory="figure_eight", conditions="realistic", initial_error="small")
    rti = _rollout(env, NMPCTracker.for_env(env, iterations=1), steps=150)[1]
    env = _env(n=2, trajectory="figure_eight", conditions="realistic", initial_error="small")
    ipopt_policy = NMPCTracker.for_env(env, solver="ipopt")
    full = _rollout(env, ipopt_policy, steps=150)[1]
    assert ipopt_policy.failures.sum() == 0
    rmse = [np.sqrt((e ** 2).mean()) for e in (rti, full)]
    assert abs(rmse[0] - rmse[1]) <= 0.05 * rmse[1], rmse


ACTUATED = {"preset": "ideal", "delay_steps": 3, "lag_tau": 0.2, "substeps": 4,
            "accel_limits": True, "wheel_limits": True}


def test_the_aware_model_predicts_the_envs_delay_and_velocity_loop():
    """Without slip and noise the actuator-aware rollout is the env's motion: the
    delay line, the lag and its acceleration clip, the substeps."""
    from wmr_gym.controllers.mpc_model import _aware_rollout

    env = _env(n=1, trajectory="line", conditions=ACTUATED, initial_error="none")
    h = env.config.dt / ACTUATED["substeps"]
    robot = env.config.robot
    policy = NMPCTracker.for_env(env, model="aware", actuators=(
        3, 0.2, 4, robot.accel_max * h, robot.alpha_max * h))  # the clip predicted too
    obs, info = env.reset(seed=0)
    start = info["pose"][0].copy()
    n = policy.horizon
    commands = np.column_stack([0.3 + 0.5 * np.sin(np.arange(n)), 2.0 * np.cos(np.arange(n))])
    commands = np.clip(commands, -policy._limits, policy._limits)
    v0 = info["reference_velocity"][0]  # a line's feedforward lies inside the limits
    queue, loop = np.tile(v0, (3, 1)), v0.copy()
    depth, n_sub, alpha, dv, dw = (int(policy._act[0]), int(policy._act[1]), *policy._act[2:5])
    res = np.empty(5 * n)
    sq = np.array([1.0, 2.0, 0.0, 0.0, 1.0])  # positions as they are
    _aware_rollout(commands.ravel().copy(), queue, depth, loop, n_sub, alpha, dv, dw,
                   policy.dt, np.zeros(3 * n), np.zeros(2 * n), sq, res)
    poses = []
    for k in range(n):
        _, _, _, _, info = env.step(policy.action_map.to_action(commands[k:k + 1],
                                                                commands[k:k + 1]))
        poses.append(info["pose"][0].copy())
    c, s = np.cos(start[2]), np.sin(start[2])
    rel = np.array([[c * (p[0] - start[0]) + s * (p[1] - start[1]),
                     -s * (p[0] - start[0]) + c * (p[1] - start[1])] for p in poses])
    # the actions are float32: the commands the env gets differ by 1e-7 relative
    np.testing.assert_allclose(res.reshape(n, 5)[:, :2], rel, atol=1e-6)


def test_the_aware_variant_tracks_where_the_nominal_one_breaks_down():
    runs = {}
    for model in ("nominal", "aware"):
        env = _env(trajectory="figure_eight", conditions="harsh")
        policy = NMPCTracker.for_env(env, model=model)
        errors = _rollout(env, policy, steps=300)[1]
        runs[model] = float(np.median(np.sqrt((errors ** 2).mean(axis=0))))
    assert runs["aware"] < 0.1 < runs["nominal"], runs


def test_the_cached_build_decides_as_a_fresh_one(monkeypatch):
    # the disk-cached real-time iteration (tree_cached_jit) against the same source
    # compiled in this process without the cache
    from wmr_gym.controllers import mpc
    from wmr_gym.core.jit import fresh_jit

    env = _env(trajectory="figure_eight", conditions="harsh", initial_error="large")
    cached = _rollout(env, NMPCTracker.for_env(env, model="aware"), steps=40)
    monkeypatch.setattr(mpc, "_rti_batch", fresh_jit(mpc._rti_batch_plain))
    fresh = _rollout(env, NMPCTracker.for_env(env, model="aware"), steps=40)
    for a, b in zip(cached, fresh, strict=True):
        np.testing.assert_array_equal(a, b)
