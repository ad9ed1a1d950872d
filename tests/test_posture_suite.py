"""The posture suite: scenarios, metrics against closed forms, the same seeds for every
policy, and the report's posture section."""

import math

import numpy as np
import pytest

from wmr_gym.controllers.gains import POSTURE_GAIN_LAWS
from wmr_gym.evaluation.posture import (
    POSTURE_BASELINES,
    POSTURE_METRICS,
    POSTURE_TUNED_LAWS,
    TRACKING_CAVEAT_LAWS,
    PostureScenario,
    posture_baseline_factories,
    posture_episode_metrics,
    posture_suite,
    run_posture_episodes,
)
from wmr_gym.evaluation.posture_report import posture_comparison, run_posture_suite
from wmr_gym.evaluation.suites import get_suite


def test_suite_covers_every_preset_and_goal_distribution():
    suite = get_suite("posture")
    assert {(sc.goals, sc.conditions) for sc in suite} == {
        (g, c) for g in ("any", "behind", "lateral", "rotation")
        for c in ("ideal", "realistic", "harsh")}
    assert len({sc.name for sc in suite}) == len(suite) == len(posture_suite())


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"goals": "nowhere"}, "goals"), ({"conditions": "stormy"}, "conditions"),
    ({"episodes": 0}, "episodes"), ({"gains": {"polr": {}}}, "gains"),
    ({"robot": "r2d2"}, "robot")])
def test_scenarios_are_checked_at_construction(kwargs, field):
    with pytest.raises(ValueError, match=f"PostureScenario.{field}"):
        PostureScenario("x", **kwargs)


def test_metrics_match_closed_forms():
    # a 1 m x 1 m square driven forward, then back along its last side: 4 m + 1 m of path,
    # one reversal; commands below 5 % of v_max count as standing, not as a direction
    corners = np.array([(0, 0), (1, 0), (1, 1), (0, 1), (0, 0), (0, 1)], float)
    pose = np.zeros((6, 3))
    pose[:, :2] = corners
    error = np.zeros((6, 3))
    error[-1] = (0.3, 0.4, -0.2)
    v = np.array([1.0, 1.0, 0.01, 1.0, -1.0])
    cmd = np.stack([v, np.zeros(5)], -1)
    m = posture_episode_metrics(pose, error, cmd, np.zeros(5, bool), (1.0, 2.0), 0.1, True, 3.0)
    assert m["path_length"] == pytest.approx(5.0)
    assert m["reversals"] == 1.0
    assert m["final_position_error"] == pytest.approx(0.5)
    assert m["final_heading_error"] == pytest.approx(0.2)
    assert m["time_to_success"] == pytest.approx(0.5) and m["success"] == 1.0
    assert m["effort"] == pytest.approx(np.mean(v**2))
    failed = posture_episode_metrics(pose, error, cmd, np.ones(5, bool), (1, 2), 0.1, False, 0)
    assert math.isinf(failed["time_to_success"]) and failed["saturated_fraction"] == 1.0
    assert set(m) == set(POSTURE_METRICS)


def test_every_policy_sees_the_same_starts_and_goals():
    sc = PostureScenario("any/harsh", "any", "harsh", episodes=6, duration=2.0)
    starts = {}
    for name, factory in posture_baseline_factories().items():
        _, traces = run_posture_episodes(factory, sc, seed=3)
        starts[name] = (np.array([t.pose[0] for t in traces]),
                        np.array([t.goal for t in traces]))
    first = next(iter(starts.values()))
    for pose0, goals in starts.values():
        np.testing.assert_array_equal(pose0, first[0])
        np.testing.assert_array_equal(goals, first[1])


def test_suite_rows_and_the_agent_comparison():
    factories = posture_baseline_factories(["polar", "move_to_pose", "nonlinear"])
    scenarios = [PostureScenario(f"any/{c}", "any", c, episodes=4, duration=15.0)
                 for c in ("ideal", "realistic")]
    rows = run_posture_suite(factories, scenarios, seed=0, progress=False)
    assert len(rows) == 3 * 2 * 4
    assert {r["seed"] for r in rows} == {0, 1, 2, 3}
    polar = [r for r in rows if r["policy"] == "polar" and r["conditions"] == "ideal"]
    assert all(r["success"] == 1.0 for r in polar)
    # the nonlinear tracker as if it were an agent: it never reaches a goal
    cmp = posture_comparison(rows, ["nonlinear"], ["polar", "move_to_pose"])
    assert [c["conditions"] for c in cmp] == ["ideal", "realistic"]
    assert all(c["agent_success"] == 0.0 and not c["beats_every_law"] for c in cmp)
    assert all(math.isinf(c["agent_time"]) for c in cmp)


def test_factories_know_the_posture_laws_and_the_caveat():
    factories = posture_baseline_factories()
    assert list(factories) == [*POSTURE_BASELINES, *POSTURE_TUNED_LAWS, *TRACKING_CAVEAT_LAWS]
    with pytest.raises(ValueError, match="unknown posture policy"):
        posture_baseline_factories(["polar", "pid"])
    sc = PostureScenario("x", gains={"polar": {"k1": 0.5}})
    from wmr_gym.envs.posture import UnicyclePostureEnv

    law = factories["polar"](UnicyclePostureEnv(), sc)
    assert law.k1 == 0.5
    assert factories["polar_2dir"](UnicyclePostureEnv(), None).both_directions


def test_tuned_posture_rows_take_the_committed_gains_of_the_scenarios_preset():
    from wmr_gym.controllers.gains import tuned_gains
    from wmr_gym.envs.posture import UnicyclePostureEnv

    assert POSTURE_TUNED_LAWS == tuple(f"{n}_tuned" for n in POSTURE_GAIN_LAWS)
    factory = posture_baseline_factories(["polar_2dir_tuned"])["polar_2dir_tuned"]
    assert factory.posture_law
    for cond in ("ideal", "harsh"):
        law = factory(UnicyclePostureEnv(), PostureScenario("x", conditions=cond))
        assert law.both_directions  # the row's fixed option is kept
        assert law.gains["rho_min"] == tuned_gains("polar_2dir", cond)["rho_min"]
    sc = PostureScenario("x", conditions="harsh", gains={"polar_2dir_tuned": {"k1": 0.5}})
    assert factory(UnicyclePostureEnv(), sc).k1 == 0.5  # a scenario's gain wins


@pytest.mark.slow(seconds=22)
def test_report_gains_a_posture_section(tmp_path):
    from wmr_gym.evaluation.harness import baseline_factories
    from wmr_gym.evaluation.report import generate_report

    suites = {"posture": [PostureScenario(f"behind/{c}", "behind", c, episodes=3)
                          for c in ("ideal", "realistic", "harsh")]}
    generate_report(baseline_factories(["nonlinear"]), suites, tmp_path / "r", progress=False)
    out = tmp_path / "r"
    text = (out / "report.md").read_text()
    assert "## Posture regulation" in text and "| polar_2dir | 100% | 100% |" in text
    for name in ("posture_results.csv", "posture_paths_ideal.png",
                 "posture_paths_realistic.png", "posture_error.png"):
        assert (out / name).stat().st_size > 0, name
    assert not (out / "results.csv").exists()  # no tracking suite ran
    lines = (out / "posture_results.csv").read_text().splitlines()
    # the laws with default and with tuned gains, MPC and the tracking laws' caveat
    rows = 8 + len(POSTURE_TUNED_LAWS)
    assert len(lines) == 1 + rows * 3 * 3 and lines[0].startswith("suite,policy,scenario,goals")
    assert "| polar_2dir_tuned |" in text


def test_the_posture_section_pools_an_agents_training_runs(tmp_path):
    pytest.importorskip("stable_baselines3")
    import gymnasium as gym

    from wmr_gym import POSTURE_ENV_ID
    from wmr_gym.controllers.agent import Agent
    from wmr_gym.controllers.prior import LawPrior
    from wmr_gym.evaluation.harness import run_suite
    from wmr_gym.evaluation.posture_report import posture_section

    class Zero:  # a network that adds nothing: the agent drives as its law
        def __init__(self, n):
            self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n,))

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros((*np.shape(obs)[:-1], 2), np.float32), state

    options = {"observation": {"previous_action": True}}
    n_obs = gym.make(POSTURE_ENV_ID, **options).observation_space.shape[0]
    runs = {}
    for seed in (0, 1):
        runs[f"zero_s{seed}"] = Agent(Zero(n_obs), env_kwargs=options, name=f"zero_s{seed}",
                                      prior=LawPrior("polar_2dir", scale=1.0))
        runs[f"zero_s{seed}"].env_id = POSTURE_ENV_ID
    policies = {**posture_baseline_factories(["polar_2dir"]), **runs}
    scenarios = [PostureScenario(f"behind/{c}", "behind", c, episodes=2)
                 for c in ("ideal", "realistic")]
    rows, _ = run_suite(policies, scenarios, 0, suite="posture", progress=False)
    text = "\n".join(posture_section(tmp_path, rows, policies, scenarios, 0))
    # one pooled row in the tables, each run in the per-run table and in the CSV
    assert "| zero | 100% | 100% |" in text and "| zero_s0 | 100% | 100% |" not in \
        text.split("### Agents over training seeds")[0]
    assert "| zero_s0 | 100% | 100% |" in text and "| zero_s1 | 100% | 100% |" in text
    csv_rows = (tmp_path / "posture_results.csv").read_text()
    assert ",zero_s0," in csv_rows and ",zero_s1," in csv_rows
