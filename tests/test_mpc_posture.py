"""Nonlinear MPC posture regulation: it reaches goals in every family under ideal and
realistic conditions, its plans stay inside the limits, it starts from the polar law's
manoeuvre, and it is deterministic."""

import numpy as np
import pytest

from wmr_gym.controllers import NMPCRegulator, PolarRegulator
from wmr_gym.controllers.mpc import constraint_rows
from wmr_gym.envs.posture import UnicyclePostureVectorEnv
from wmr_gym.envs.vector_env import UnicycleTrackingVectorEnv
from wmr_gym.evaluation.posture import (
    PostureScenario,
    posture_baseline_factories,
    run_posture_episodes,
)


def _rollout(env, policy, steps, seed=0):
    obs, _ = env.reset(seed=seed)
    actions, plans = [], []
    for _ in range(steps):
        action = policy.predict(obs)[0]
        actions.append(action.copy())
        plans.append(policy._plans.copy())
        obs, *_ = env.step(action)
    return np.array(actions), np.array(plans)


@pytest.mark.parametrize("goals", ["behind", "lateral"])
@pytest.mark.parametrize("conditions", ["ideal", "realistic"])
def test_it_reaches_goals_behind_and_beside_the_robot(goals, conditions):
    scenario = PostureScenario("s", goals, conditions, episodes=8)
    factories = posture_baseline_factories(["nmpc", "polar_2dir"])
    ours, _ = run_posture_episodes(factories["nmpc"], scenario)
    law, _ = run_posture_episodes(factories["polar_2dir"], scenario)
    assert all(m["success"] for m in ours)
    # sooner than the polar law, whose path is a smooth spiral (measured: about 2x)
    assert np.median([m["time_to_success"] for m in ours]) < np.median(
        [m["time_to_success"] for m in law])


@pytest.mark.parametrize("conditions", ["realistic", "harsh"])
def test_planned_inputs_never_leave_the_limits(conditions):
    env = UnicyclePostureVectorEnv(4, goals="any", conditions=conditions)
    policy = NMPCRegulator.for_env(env)
    assert policy.diamond is not None and policy.rate is not None
    _, plans = _rollout(env, policy, 150)
    index, coef, bound, rate_rows = constraint_rows(
        policy.horizon, policy.action_map.v_max, policy.action_map.omega_max,
        policy.diamond, policy.rate, policy.stage_periods)
    u = plans.reshape(-1, 2 * policy.horizon)
    rows = coef[:, 0] * u[:, index[:, 0]] + coef[:, 1] * u[:, index[:, 1]]
    assert np.all(rows[:, rate_rows:] <= bound[rate_rows:] + 1e-8)  # box, diamond, later rates
    steps = np.abs(np.diff(plans[:, :, :2], axis=0))  # applied inputs within the rate limits
    assert np.all(steps <= np.array(policy.rate) + 1e-8)
    assert policy.failures.sum() == 0


def test_the_first_plan_starts_from_the_polar_laws_manoeuvre():
    env = UnicyclePostureVectorEnv(6, goals="behind", conditions="ideal")
    policy = NMPCRegulator.for_env(env)
    obs, _ = env.reset(seed=3)
    plan = policy.warm_plan(obs[:, policy.layout.error].astype(np.float64))
    law = PolarRegulator.for_env(env, both_directions=True)
    # the law reads the polar coordinates of the float32 observation, the plan computes
    # them from its error: they agree to float32's precision
    np.testing.assert_allclose(plan[:, :2], law.command(obs), rtol=0, atol=1e-5)
    assert np.all(plan[:, 0] < 0)  # goals behind: the law backs up towards them


def test_two_runs_give_the_same_actions_bit_for_bit():
    runs = []
    for _ in range(2):
        env = UnicyclePostureVectorEnv(4, goals="any", conditions="harsh")
        runs.append(_rollout(env, NMPCRegulator.for_env(env), 100)[0])
    assert runs[0].tobytes() == runs[1].tobytes()


def test_a_failed_solve_applies_the_plan_inside_the_limits():
    env = UnicyclePostureVectorEnv(3, goals="any", conditions="realistic")
    policy = NMPCRegulator.for_env(env)
    obs, _ = env.reset(seed=0)
    policy.predict(obs)
    policy._last[:] = [50.0, 50.0]  # a previous input no rate limit can leave: infeasible
    command = policy.command(obs)
    assert np.all(policy.failures == 1)
    assert np.all(np.abs(command) <= policy._limits + 1e-12)


def test_episode_start_forgets_a_rows_plan():
    env = UnicyclePostureVectorEnv(2, goals="any", conditions="ideal")
    policy = NMPCRegulator.for_env(env)
    obs, _ = env.reset(seed=0)
    first = policy.predict(obs)[0]
    policy.predict(obs)
    again = policy.predict(obs, episode_start=np.array([True, True]))[0]
    np.testing.assert_array_equal(again, first)


@pytest.mark.parametrize("kwargs, match", [
    ({"horizon": 0}, "horizon: must be a whole number"),
    ({"stage_periods": 1.5}, "stage_periods: must be a whole number"),
    ({"q_p": -1.0}, "q_p"),
    ({"s_v": -1.0}, "s_v"),
])
def test_bad_settings_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        NMPCRegulator.for_env(UnicyclePostureVectorEnv(1), **kwargs)


def test_a_tracking_env_is_refused():
    with pytest.raises(ValueError, match="no wmr_gym posture env"):
        NMPCRegulator.for_env(UnicycleTrackingVectorEnv(1))
