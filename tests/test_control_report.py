"""The control reviewer's metrics: CVaR, steps at a constraint, solver failures, and the
robustness scores, against hand-computed values."""

import numpy as np
import pytest

from wmr_gym.controllers import NonlinearController
from wmr_gym.evaluation import Scenario, run_episodes
from wmr_gym.evaluation.control_report import (
    ROBUSTNESS_THRESHOLD,
    control_md,
    control_metrics,
    robustness_scores,
)
from wmr_gym.evaluation.metrics import CONSTRAINT_RTOL, at_constraint, cvar


def test_cvar_is_the_mean_of_the_worst_share():
    assert cvar([1.0, 2.0, 3.0, 4.0], 0.5) == 3.5
    assert cvar([1.0, 2.0, 3.0], 0.5) == 2.5  # the worst ceil(1.5) = 2
    assert cvar([1.0, 5.0, 3.0], 0.01) == 5.0  # at least one: the worst
    assert cvar([2.0, 4.0], 1.0) == 3.0  # all: the mean
    assert np.isnan(cvar([]))


def test_a_command_on_the_box_or_the_diamond_is_at_a_constraint():
    limits, wheel = (1.0, 2.0), (0.2, 0.8)  # |v| + 0.2 |omega| <= 0.8
    edge = 1.0 - CONSTRAINT_RTOL / 2
    command = np.array([[0.5, 0.5],        # inside both
                        [-edge, 0.0],      # on the box's v edge
                        [0.0, 2.0],        # on the box's omega edge (the diamond: 0.4)
                        [0.6, 1.0],        # on the diamond: 0.6 + 0.2 = 0.8
                        [0.1, 0.1]])       # inside, but clipped by the env
    saturated = np.array([False, False, False, False, True])
    np.testing.assert_array_equal(at_constraint(command, saturated, limits, wheel),
                                  [False, True, True, True, True])
    # without wheel limits the diamond is no constraint
    np.testing.assert_array_equal(at_constraint(command, saturated, limits),
                                  [False, True, True, False, True])


class _Failing:
    """The nonlinear law, counting a 'failure' at every other decision of each row."""

    def __init__(self, env):
        self.law = NonlinearController.for_env(env)
        self.failures = np.zeros(env.num_envs, dtype=np.int64)
        self.calls = 0

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.calls += 1
        self.failures += self.calls % 2
        return self.law.predict(obs)


def test_a_policys_failures_are_counted_per_episode_until_it_ends():
    sc = Scenario("t", "circle", "ideal", "small", episodes=3, duration=1.0)  # 20 decisions
    metrics, _ = run_episodes(lambda env, _: _Failing(env), sc)
    assert [m["solver_failures"] for m in metrics] == [10.0, 10.0, 10.0]
    laws, _ = run_episodes(lambda env, _: NonlinearController.for_env(env), sc)
    assert [m["solver_failures"] for m in laws] == [0.0, 0.0, 0.0]


def _row(policy, conditions, rmse, success=1.0, suite="standard", scenario="s", **extra):
    return {"suite": suite, "policy": policy, "scenario": scenario, "conditions": conditions,
            "position_rmse": rmse, "success": success, **extra}


def test_control_metrics_pool_seeds_and_sum_failures():
    rows = [_row("ppo_s0", "ideal", 1.0, constraint_steps=4.0),
            _row("ppo_s1", "ideal", 3.0, 0.0, constraint_steps=2.0),
            _row("nmpc", "ideal", 0.5, solver_failures=2.0, constraint_steps=0.0),
            _row("nmpc", "ideal", 0.7, solver_failures=1.0, constraint_steps=10.0),
            _row("nmpc", "ideal", 9.0, suite="caveats")]
    got = control_metrics(rows)
    assert got[("ppo", "ideal")] == {"cvar_rmse": 3.0, "failure_rate": 0.5,
                                     "constraint_steps": 3.0, "solver_failures": 0.0}
    assert got[("nmpc", "ideal")] == pytest.approx(
        {"cvar_rmse": 0.7, "failure_rate": 0.0, "constraint_steps": 5.0,
         "solver_failures": 3.0})
    assert set(got) == {("ppo", "ideal"), ("nmpc", "ideal")}


def test_a_robustness_score_is_the_share_of_passing_episodes_on_the_axis():
    t = ROBUSTNESS_THRESHOLD
    rows = [_row("law", None, t / 2, suite="robustness", scenario="delay/0"),
            _row("law", None, t, suite="robustness", scenario="delay/4"),
            _row("law", None, 2 * t, suite="robustness", scenario="delay/4"),
            _row("law", None, t / 2, 0.0, suite="robustness", scenario="delay/4"),  # lost
            _row("law", None, t / 2, suite="robustness", scenario="slip/1"),
            _row("law", None, t / 2, suite="standard", scenario="delay/0")]
    assert robustness_scores(rows) == {("law", "delay"): 0.5, ("law", "slip"): 1.0}
    text = "\n".join(control_md(rows))
    assert "## Robustness scores" in text and "| law | 0.50 | 1.00 | 0.75 |" in text


def _episode(suite, policy, scenario, conditions, rmse, smoothness=1.0, success=1.0):
    return {"suite": suite, "policy": policy, "scenario": scenario, "conditions": conditions,
            "position_rmse": rmse, "smoothness": smoothness, "success": success}


def test_smoothness_ratio_is_the_best_agents_median_over_the_best_laws():
    from wmr_gym.evaluation.control_report import smoothness_ratios

    rows = []
    for k in range(8):  # kanayama is the best law (IQM), ppo the best agent
        rows += [_episode("standard", "kanayama", f"s{k % 2}", "harsh", 0.2 + 0.001 * k, 2.0 + k),
                 _episode("standard", "nonlinear", f"s{k % 2}", "harsh", 0.3, 0.1),
                 _episode("standard", "ppo_s0", f"s{k % 2}", "harsh", 0.1, 10.0),
                 _episode("standard", "ppo_s1", f"s{k % 2}", "harsh", 0.1, 12.0)]
    (s,) = smoothness_ratios(rows)
    assert (s["agent"], s["law"]) == ("ppo", "kanayama")
    assert s["law_smoothness"] == 5.5 and s["agent_smoothness"] == 11.0  # medians
    assert s["ratio"] == 2.0


def test_reverse_runs_are_each_runs_against_the_best_law_on_reverse():
    from wmr_gym.evaluation.control_report import reverse_runs

    rows = [_episode("caveats", "kanayama", "reverse", "ideal", v) for v in (0.5, 0.6, 0.7)]
    rows += [_episode("caveats", "nmpc", "reverse", "ideal", 0.01)]  # MPC is no law to beat
    rows += [_episode("caveats", "ppo_s0", "reverse", "ideal", v, success=ok)
             for v, ok in ((0.6, 1.0), (0.9, 0.0), (1.2, 1.0), (3.0, 1.0))]
    rows += [_episode("caveats", "ppo_s0", "far_start", "ideal", 9.0)]
    (run,) = reverse_runs(rows)
    assert run["run"] == "ppo_s0" and run["law"] == "kanayama" and run["law_median"] == 0.6
    assert run["median"] == pytest.approx(1.05) and run["kept"] == 0.75
    assert run["ratio"] == pytest.approx(1.75)
