"""Nonlinear MPC posture regulation: it reaches goals in every family under ideal and
realistic conditions, its plans stay inside the limits, it starts from the polar law's
manoeuvre, and it is deterministic."""

import numpy as np
import pytest

from wmr_gym.controllers import NMPCRegulator, PolarRegulator
from wmr_gym.controllers.mpc import constraint_rows
from wmr_gym.controllers.mpc_posture import DISTURBED_TERMINAL_RADIUS
from wmr_gym.envs.posture import UnicyclePostureVectorEnv
from wmr_gym.envs.vector_env import UnicycleTrackingVectorEnv
from wmr_gym.evaluation.posture import (
    PostureScenario,
    posture_baseline_factories,
    run_posture_episodes,
)
from wmr_gym.tasks.posture.stage import polar_coordinates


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
def test_it_reaches_goals_behind_and_beside_the_robot_with_no_more_reversals(goals,
                                                                              conditions):
    scenario = PostureScenario("s", goals, conditions, episodes=8)
    factories = posture_baseline_factories(["nmpc", "polar_2dir"])
    ours, _ = run_posture_episodes(factories["nmpc"], scenario)
    law, _ = run_posture_episodes(factories["polar_2dir"], scenario)
    assert all(m["success"] for m in ours)
    assert sum(m["reversals"] for m in ours) <= sum(m["reversals"] for m in law)
    if conditions == "ideal":  # MPC all the way: sooner than the law's spiral (about 2x)
        assert np.median([m["time_to_success"] for m in ours]) < np.median(
            [m["time_to_success"] for m in law])


def test_without_the_direction_bound_the_plan_parks_in_reversals():
    scenario = PostureScenario("s", "lateral", "ideal", episodes=4)
    free, _ = run_posture_episodes(
        lambda env, sc: NMPCRegulator.for_env(env, one_direction=False), scenario)
    assert all(m["success"] for m in free)
    assert np.mean([m["reversals"] for m in free]) >= 1.0  # measured: 3.2 an episode


def test_every_plan_keeps_the_first_plans_direction():
    env = UnicyclePostureVectorEnv(6, goals="any", conditions="ideal")
    policy = NMPCRegulator.for_env(env)
    assert policy.terminal_radius == 0.0
    _, plans = _rollout(env, policy, 60)
    v = plans[:, :, 0::2]
    direction = np.sign(plans[0, :, 0])
    assert np.all(direction != 0.0)
    np.testing.assert_array_equal(policy._direction, direction)
    assert np.all(v * direction[None, :, None] >= -1e-9)


def test_within_the_terminal_set_the_polar_law_drives_in_the_episodes_direction():
    env = UnicyclePostureVectorEnv(4, goals="behind", conditions="realistic")
    policy = NMPCRegulator.for_env(env)
    assert policy.terminal_radius == DISTURBED_TERMINAL_RADIUS
    obs, _ = env.reset(seed=1)
    policy.predict(obs)  # the first decision plans: the direction is backwards
    np.testing.assert_array_equal(policy._direction, -1.0)
    near = obs.copy()
    err = near[:, policy.layout.error]
    err[:, :2] *= 0.2 / np.hypot(err[:, 0], err[:, 1])[:, None]  # 0.2 m from the goal
    near[:, policy.layout.error] = err
    command = policy.command(near)
    v, w = policy.polar_inputs(err.astype(np.float64), policy._direction)
    np.testing.assert_allclose(command, np.stack([v, w], axis=-1))
    assert np.all(command[:, 0] <= 0.0)
    # on the reversed robot the forward law is the two-direction law's backward branch
    law = PolarRegulator.for_env(env, both_directions=True)
    behind = np.abs(np.arctan2(err[:, 1], err[:, 0])) > np.pi / 2
    e = err.astype(np.float64)
    expected = np.stack(policy.inside_limits(*law.regulate(*e.T, *polar_coordinates(e).T)),
                        axis=-1)
    np.testing.assert_allclose(command[behind], expected[behind], atol=1e-5)
    assert behind.any()


def test_for_env_chooses_the_terminal_set_from_the_disturbances():
    for conditions, radius in (("ideal", 0.0), ("realistic", DISTURBED_TERMINAL_RADIUS),
                               ("harsh", DISTURBED_TERMINAL_RADIUS)):
        env = UnicyclePostureVectorEnv(1, conditions=conditions)
        assert NMPCRegulator.for_env(env).terminal_radius == radius
    env = UnicyclePostureVectorEnv(1, conditions="realistic")
    assert NMPCRegulator.for_env(env, terminal_radius=0.1).terminal_radius == 0.1


@pytest.mark.parametrize("conditions", ["realistic", "harsh"])
def test_planned_inputs_never_leave_the_limits(conditions):
    env = UnicyclePostureVectorEnv(4, goals="any", conditions=conditions)
    policy = NMPCRegulator.for_env(env)
    assert policy.diamond is not None and policy.rate is not None
    obs, _ = env.reset(seed=0)
    plans, sent, terminal = [], [], []
    for _ in range(150):
        action = policy.predict(obs)[0]
        plans.append(policy._plans.copy())
        sent.append(policy._last.copy())
        terminal.append(policy._terminal.copy())
        obs, *_ = env.step(action)
    plans, sent, terminal = np.array(plans), np.array(sent), np.array(terminal)
    assert terminal.any() and not terminal.all()  # both modes were driven
    index, coef, bound, rate_rows = constraint_rows(
        policy.horizon, policy.action_map.v_max, policy.action_map.omega_max,
        policy.diamond, policy.rate, policy.stage_periods)
    u = plans.reshape(-1, 2 * policy.horizon)
    rows = coef[:, 0] * u[:, index[:, 0]] + coef[:, 1] * u[:, index[:, 1]]
    assert np.all(rows[:, rate_rows:] <= bound[rate_rows:] + 1e-8)  # box, diamond, later rates
    # the inputs the MPC sent are within the rate limits of the input sent before
    # (the terminal law's are not: the env's acceleration limits apply to them)
    steps = np.abs(np.diff(sent, axis=0))[~terminal[1:]]
    assert np.all(steps <= np.array(policy.rate) + 1e-8)
    half, rim = policy.diamond  # every input sent is inside the box and the diamond
    assert np.all(np.abs(sent[..., 0]) + half * np.abs(sent[..., 1]) <= rim + 1e-8)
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
    ({"one_direction": 1}, "one_direction: must be True or False"),
    ({"terminal_radius": -0.1}, "terminal_radius"),
])
def test_bad_settings_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        NMPCRegulator.for_env(UnicyclePostureVectorEnv(1), **kwargs)


def test_a_tracking_env_is_refused():
    with pytest.raises(ValueError, match="no wmr_gym posture env"):
        NMPCRegulator.for_env(UnicycleTrackingVectorEnv(1))
