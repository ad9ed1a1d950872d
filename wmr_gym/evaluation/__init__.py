"""The benchmark protocol: scenarios, suites, metrics and the vectorized harness.

Importing the package registers both tasks (:data:`~wmr_gym.evaluation.runner.TASKS`:
tracking in :mod:`~wmr_gym.evaluation.harness`, posture in
:mod:`~wmr_gym.evaluation.posture`), so :func:`run_batch` runs a scenario of either.
"""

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
from wmr_gym.evaluation.runner import TASKS, EvaluationTask, run_batch, run_batches, task_of
from wmr_gym.evaluation.scenarios import Scenario, scenario_from_dict
from wmr_gym.evaluation.suites import SUITES, get_suite

__all__ = [
    "EvaluationTask",
    "TASKS",
    "run_batch",
    "run_batches",
    "task_of",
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
