"""The held-out suite: families and initial errors apart from every agent's training and
selection and from the laws' tuning."""

import json
from pathlib import Path

from wmr_gym.evaluation.scenarios import (
    HOLDOUT_FAMILIES,
    HOLDOUT_INITIAL_ERRORS,
    SELECTION_FAMILIES,
    holdout_suite,
    standard_suite,
)
from wmr_gym.evaluation.suites import get_suite
from wmr_gym.robot.conditions import INITIAL_ERRORS

ROOT = Path(__file__).resolve().parents[1]


def _positions(name):
    e = INITIAL_ERRORS[name]
    return e.position_min, e.position_max


def test_holdout_families_are_apart_from_training_selection_tuning_and_the_standard_suite():
    seen = {*SELECTION_FAMILIES, "random", *(sc.trajectory for sc in standard_suite())}
    assert not set(HOLDOUT_FAMILIES) & seen
    for config in ROOT.glob("agents/pretrained/*/config.json"):
        env = json.loads(config.read_text())["env_kwargs"]
        if "trajectory" in env:  # tracking agents: what they trained on
            assert env["trajectory"] not in HOLDOUT_FAMILIES, config
            assert env["initial_error"] not in HOLDOUT_INITIAL_ERRORS, config


def test_holdout_initial_errors_lie_apart_from_small_and_large():
    for name in HOLDOUT_INITIAL_ERRORS:
        low, high = _positions(name)
        for other in ("small", "large"):  # selection's and tuning's (training: large)
            o_low, o_high = _positions(other)
            assert high <= o_low or low >= o_high, (name, other)


def test_the_holdout_suite_runs_every_preset_on_every_holdout_family():
    suite = get_suite("holdout")
    assert suite == holdout_suite()
    cells = {(sc.trajectory, sc.conditions, sc.initial_error) for sc in suite}
    assert cells == {(f, c, i) for f in HOLDOUT_FAMILIES for i in HOLDOUT_INITIAL_ERRORS
                     for c in ("ideal", "realistic", "harsh")}
    assert all(sc.episodes == 32 for sc in suite)
