"""The benchmark protocol: scenarios, suites, metrics and the vectorized harness."""

from wmr_gym.evaluation.harness import (
    Trace,
    baseline_factories,
    run_episodes,
    run_episodes_loop,
    run_suite,
)
from wmr_gym.evaluation.metrics import METRICS, episode_metrics, median_ci
from wmr_gym.evaluation.posture import (
    POSTURE_METRICS,
    PostureScenario,
    posture_baseline_factories,
    posture_suite,
    run_posture_episodes,
)
from wmr_gym.evaluation.scenarios import Scenario, scenario_from_dict
from wmr_gym.evaluation.suites import SUITES, get_suite

__all__ = [
    "METRICS",
    "POSTURE_METRICS",
    "PostureScenario",
    "SUITES",
    "Scenario",
    "Trace",
    "baseline_factories",
    "episode_metrics",
    "get_suite",
    "median_ci",
    "posture_baseline_factories",
    "posture_suite",
    "run_episodes",
    "run_episodes_loop",
    "run_posture_episodes",
    "run_suite",
    "scenario_from_dict",
]
