"""The one episode runner (wmr_gym.evaluation.runner) and its registry of tasks."""

import numpy as np
import pytest

from wmr_gym.controllers import NonlinearController, PolarRegulator
from wmr_gym.evaluation import TASKS, Scenario, run_batch, task_of
from wmr_gym.evaluation.harness import TRACKING_TASK, run_episodes_loop
from wmr_gym.evaluation.posture import POSTURE_TASK, PostureScenario


def test_both_tasks_are_registered_and_found_from_their_scenarios():
    assert TASKS == {"tracking": TRACKING_TASK, "posture": POSTURE_TASK}
    assert task_of(Scenario("s", "circle", "ideal", "small")) is TRACKING_TASK
    assert task_of(PostureScenario("p", "any", "ideal")) is POSTURE_TASK
    with pytest.raises(ValueError, match="no task runs a str"):
        task_of("scenario")


def test_the_batch_runner_is_the_single_env_loop_episode_by_episode():
    sc = Scenario("s", "figure_eight", "realistic", "large", episodes=3, duration=4.0)
    factory = lambda env, scenario: NonlinearController.for_env(env)  # noqa: E731
    batch, traces = run_batch(factory, sc, seed=7)
    loop, loop_traces = run_episodes_loop(factory, sc, seed=7)
    for m, n in zip(batch, loop, strict=True):
        assert {k: v for k, v in m.items() if k != "compute_us"} == {
            k: v for k, v in n.items() if k != "compute_us"}
    for a, b in zip(traces, loop_traces, strict=True):
        np.testing.assert_array_equal(a.pose, b.pose)


@pytest.mark.parametrize("scenario,law", [
    (Scenario("s", "figure_eight", "realistic", "large", episodes=3, duration=4.0),
     NonlinearController),
    (PostureScenario("p", "any", "realistic", episodes=3, duration=4.0), PolarRegulator)])
def test_the_runner_holds_no_outputs_across_a_step(monkeypatch, scenario, law):
    """The simulator writes each step into the last step's output arrays when nobody
    else holds them (Simulator.new_outputs): the runner keeps copies, not the arrays,
    so an episode of 80 steps allocates outputs at the reset and at the first step."""
    import wmr_gym.sim.simulator as simulator

    made = []
    allocate = simulator.allocate
    monkeypatch.setattr(simulator, "allocate",
                        lambda *args, **kw: made.append(1) or allocate(*args, **kw))
    metrics, _ = run_batch(lambda env, sc: law.for_env(env), scenario, seed=3)
    assert len(metrics) == 3 and len(made) <= 3


@pytest.mark.parametrize("scenarios,law", [
    ([Scenario("a", "figure_eight", "realistic", "large", episodes=3, duration=4.0),
      Scenario("b", "square", "harsh", "small", episodes=2, duration=2.5),
      Scenario("c", "circle", "ideal", "large", episodes=1, duration=3.0)], NonlinearController),
    ([PostureScenario("p", "any", "realistic", episodes=3, duration=4.0),
      PostureScenario("q", "behind", "harsh", episodes=2, duration=6.0)], PolarRegulator)])
def test_scenarios_side_by_side_are_each_scenario_alone(scenarios, law):
    """run_batches steps several scenarios' batches together (a law decides for each
    batch on its own): every episode's metrics and trace are run_batch's, exactly."""
    from wmr_gym.evaluation import run_batches

    factory = lambda env, sc: law.for_env(env)  # noqa: E731
    side_by_side = run_batches(factory, scenarios, seed=11)
    for sc, (metrics, traces) in zip(scenarios, side_by_side, strict=True):
        alone, alone_traces = run_batch(factory, sc, seed=11)
        assert len(metrics) == sc.episodes
        for m, a in zip(metrics, alone, strict=True):
            assert {k: v for k, v in m.items() if k != "compute_us"} == {
                k: v for k, v in a.items() if k != "compute_us"}
        for t, u in zip(traces, alone_traces, strict=True):
            np.testing.assert_array_equal(t.pose, u.pose)


def test_policies_of_different_kinds_side_by_side_decide_each_alone():
    """Only policies of one class decide together: a factory that builds a law for one
    scenario and another policy for the next gets one call per policy."""
    from wmr_gym.evaluation import run_batches

    class Together(NonlinearController):
        @staticmethod
        def predict_together(policies, observations):
            raise AssertionError("asked to decide for policies of two kinds")

    scenarios = [Scenario(f"s{i}", "circle", "ideal", "small", episodes=2, duration=1.0)
                 for i in range(2)]
    kinds = iter([Together, NonlinearController])
    side_by_side = run_batches(lambda env, sc: next(kinds).for_env(env), scenarios, seed=2)
    assert [len(metrics) for metrics, _ in side_by_side] == [2, 2]


def test_the_runner_runs_posture_scenarios_with_their_options():
    sc = PostureScenario("ring", "any", "ideal", episodes=2, duration=10.0)
    factory = lambda env, scenario: PolarRegulator.for_env(env)  # noqa: E731
    options = {"initial_pose": np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]]),
               "goal_pose": (0.0, 0.0, 0.0)}
    metrics, traces = run_batch(factory, sc, seed=0, options=options)
    assert len(metrics) == 2 and set(POSTURE_TASK.metrics) <= set(metrics[0])
    np.testing.assert_array_equal(traces[0].pose[0], (1.0, 0.0, 0.0))
    assert all(m["success"] == 1.0 for m in metrics)


class _Transposed:
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((2, len(obs)), np.float32), None


class _Flat:
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros(2 * len(obs), np.float32), None


@pytest.mark.parametrize("policy, shape", [(_Transposed(), "(2, 3)"), (_Flat(), "(6,)")])
def test_actions_of_the_wrong_shape_name_the_policy_and_are_not_reshaped(policy, shape):
    sc = Scenario("s", "circle", "ideal", "small", episodes=3, duration=1.0)
    with pytest.raises(ValueError, match=rf"policy {type(policy).__name__}: predict returned "
                       rf"actions of shape \{shape[:-1]}\) for 3 observations; expected \(3, 2\)"):
        run_batch(lambda env, scenario: policy, sc)
