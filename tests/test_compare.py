"""Naming a policy for the evaluation: the accepted forms and their errors."""

import re

import numpy as np
import pytest

import wmr_gym
from wmr_gym.controllers import NonlinearController
from wmr_gym.evaluation import Scenario
from wmr_gym.evaluation.compare import (
    check_compared,
    check_reference,
    comparison_table,
    load_policy,
)


class Straight:
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros(np.shape(obs)[:-1] + (2,), np.float32), None


def make_straight(env):
    return Straight()


INSTANCE = Straight()


@pytest.mark.parametrize("attr", ["Straight", "make_straight", "INSTANCE"])
def test_classes_objects_and_factories_are_policies(attr):
    name, factory = load_policy(f"{__name__}:{attr}")
    env = wmr_gym.UnicycleTrackingEnv()
    assert name == attr and hasattr(factory(env, None), "predict")


def test_a_controller_class_is_built_for_the_env():
    name, factory = load_policy("wmr_gym.controllers:NonlinearController")
    assert isinstance(factory(wmr_gym.UnicycleTrackingEnv(), None), NonlinearController)


def test_reference_must_cover_the_scenarios_and_seeds():
    sc = Scenario("line/ideal/small", "line", "ideal", "small", episodes=2)
    rows = [{"suite": "standard", "scenario": sc.name, "seed": s, "policy": p,
             "conditions": "ideal", "position_rmse": v}
            for s in (0, 1) for p, v in (("nonlinear", 0.2), ("point_b", 0.1))]
    assert check_reference(rows, {"standard": [sc]}, 0) == ["nonlinear", "point_b"]
    with pytest.raises(ValueError, match="seed 2"):
        check_reference(rows, {"standard": [sc]}, 1)
    mine = [{**r, "policy": "mine", "position_rmse": 0.05} for r in rows[:2]]
    text = comparison_table(mine, rows, ["mine"], ["nonlinear", "point_b"])
    assert "| mine / best law | 0.50 vs point_b |" in text and "best agent" not in text


def test_the_comparison_takes_tuned_laws_and_pools_agents_seeds():
    sc = Scenario("line/ideal/small", "line", "ideal", "small", episodes=2)
    values = {"nonlinear": 0.2, "point_b_tuned": 0.1, "ppo_s0": 0.04, "ppo_s1": 0.08,
              "feedforward": 0.01}
    rows = [{"suite": "standard", "scenario": sc.name, "seed": s, "policy": p,
             "conditions": "ideal", "position_rmse": v}
            for s in (0, 1) for p, v in values.items()]
    found = check_reference(rows, {"standard": [sc]}, 0)
    assert found == ["feedforward", "nonlinear", "point_b_tuned", "ppo"]  # laws first
    assert check_compared(None, found, "x.csv") == found
    with pytest.raises(ValueError, match="'pid' has no results in x.csv"):
        check_compared(["nonlinear", "pid"], found, "x.csv")
    mine = [{**r, "policy": "mine", "position_rmse": 0.05} for r in rows[:2]]
    text = comparison_table(mine, rows, ["mine"], found)
    # the open loop is no law to beat; the agent's seeds pool (median of 0.04, 0.08 x 2)
    assert "| mine / best law | 0.50 vs point_b_tuned |" in text
    assert "| mine / best agent | 0.83 vs ppo |" in text


def _table(tmp_path, cell=None, seed="0"):
    import csv

    from wmr_gym.evaluation.compare import KEY_COLUMNS

    path = tmp_path / "results.csv"
    row = {"suite": "standard", "policy": "nonlinear", "scenario": "s", "trajectory": "line",
           "conditions": "ideal", "initial_error": "small", "episode": "0", "seed": seed,
           "position_rmse": "0.1" if cell is None else cell}
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=[*KEY_COLUMNS, "position_rmse"])
        writer.writeheader()
        writer.writerow(row)
    return path


@pytest.mark.parametrize("cell, seed, message", [
    ("nan", "0", "line 2, column position_rmse: NaN"),
    ("fast", "0", "line 2, column position_rmse: not a number ('fast')"),
    ("0.1", "", "line 2, column seed: not a number ('')"),
])
def test_a_bad_cell_of_a_results_table_names_the_file_line_and_column(tmp_path, cell, seed,
                                                                      message):
    from wmr_gym.evaluation.compare import read_results

    path = _table(tmp_path, cell, seed)
    with pytest.raises(ValueError, match=re.escape(f"{path}: {message}")):
        read_results(path)


def test_a_binary_or_cut_results_table_is_named(tmp_path):
    from wmr_gym.evaluation.compare import read_results

    path = tmp_path / "results.csv"
    path.write_bytes(bytes([0, 255, 254]) + b" garbage")
    with pytest.raises(ValueError, match="results.csv: not a"):
        read_results(path)
    assert read_results(_table(tmp_path))[0]["position_rmse"] == 0.1
