"""Gain tuning on Ray Tune: the search space, the objective, a small sweep that
resumes, and the tuned gains loaded by name."""

import csv
import json
import math

import numpy as np
import pytest

from wmr_gym.controllers import (
    POSTURE_BASELINES,
    NonlinearController,
    PointBController,
)
from wmr_gym.controllers.gains import (
    GAIN_SPACES,
    POSTURE_GAIN_LAWS,
    TUNED_GAINS,
    objective_unit,
    tuned_gains,
)
from wmr_gym.envs.env import UnicycleTrackingEnv
from wmr_gym.evaluation.harness import baseline_factories, is_law, tuned_preset
from wmr_gym.evaluation.scenarios import Scenario
from wmr_gym.sweeps.gains import TUNING_SEED, default_gains, gain_objective, tuned_law_class


def test_gain_spaces_name_real_gains_within_sensible_bounds():
    for law, space in GAIN_SPACES.items():
        params = tuned_law_class(law).gain_defaults()
        for gain, (low, high, _) in space.items():
            assert gain in params, (law, gain)
            assert 0 < low < high, (law, gain)
        # each search starts from the law's defaults, which lie within the bounds
        assert set(default_gains(law)) == set(space), law
    assert GAIN_SPACES["linearized"]["zeta"][1] < 1  # an underdamped design: zeta < 1
    assert TUNING_SEED >= 10_000 + 1000  # disjoint from the report and the held-out seeds
    assert set(POSTURE_GAIN_LAWS) <= set(POSTURE_BASELINES) and "nmpc" not in POSTURE_GAIN_LAWS
    assert {objective_unit(law) for law in POSTURE_GAIN_LAWS} == {"s"}
    assert objective_unit("kanayama") == "m"


def test_posture_objective_is_the_mean_time_with_failures_at_twice_the_limit():
    # under harsh noise (3 cm) a guard of 2 cm lets the noise turn the bearing at random
    # and few episodes end well; a guard wider than the noise turns in place instead
    narrow = gain_objective("polar_2dir", {}, "harsh", episodes=2)
    wide = gain_objective("polar_2dir", {"rho_min": 0.06, "k_turn": 1.0}, "harsh", episodes=2)
    assert 0 < wide < narrow <= 40.0  # 20 s episodes: a failure costs 40 s
    # without noise the same wide guard stops 6 cm short of a 2 cm tolerance
    assert gain_objective("polar_2dir", {"rho_min": 0.06}, "ideal", episodes=2) > \
        2 * gain_objective("polar_2dir", {}, "ideal", episodes=2)


def test_objective_is_the_median_with_lost_episodes_worst():
    value = gain_objective("nonlinear", {}, "ideal", episodes=2)
    assert 0 < value < 1
    # a linear design of 0.02 rad/s cannot catch up from 2 m: every large start is lost
    # or far off, and the median of RMSEs (lost ones infinite) is much worse
    assert gain_objective("linearized", {"a": 0.02}, "ideal", episodes=2) > 5 * value


def test_committed_tuned_gains_load_by_name_and_lie_in_their_bounds():
    data = json.loads(TUNED_GAINS.read_text())
    for key in ("search", "budget", "objective", "seeds", "date", "bounds", "wall_time_s"):
        assert key in data, key
    for cond in ("ideal", "realistic", "harsh"):
        for law, space in GAIN_SPACES.items():
            gains = tuned_gains(law, cond)
            assert set(gains) == set(space)
            for gain, (low, high, _) in space.items():
                assert low <= gains[gain] <= high, (cond, law, gain)
            # the search is only kept where it did not lose to the defaults on its own seeds
            unit = objective_unit(law)
            assert data[f"objective_{unit}"][cond][law] <= \
                data[f"default_objective_{unit}"][cond][law]
    env = UnicycleTrackingEnv()
    law = NonlinearController.for_env(env, gains="tuned", conditions="harsh")
    assert law.gains["b"] == pytest.approx(tuned_gains("nonlinear", "harsh")["b"])
    assert NonlinearController.for_env(env, gains="tuned", conditions="harsh",
                                       zeta=0.5).zeta == 0.5  # a given gain wins
    with pytest.raises(ValueError, match="needs conditions"):
        NonlinearController.for_env(env, gains="tuned")
    with pytest.raises(ValueError, match="'tuned' or None"):
        NonlinearController.for_env(env, gains="best")
    with pytest.raises(ValueError, match="no gains"):
        tuned_gains("nonlinear", "stormy")


def test_tuned_factories_pick_the_scenarios_preset():
    factories = baseline_factories(["nonlinear", "point_b", "feedforward"], tuned=True)
    assert list(factories) == ["nonlinear_tuned", "point_b_tuned"]  # open loop has no gains
    assert all(is_law(n) for n in factories) and not is_law("ppo")
    env = UnicycleTrackingEnv()
    sc = Scenario("sq", "square", "harsh", point_b=True)
    law = factories["point_b_tuned"](env, sc)
    assert isinstance(law, PointBController) and law.reference == "point"
    assert law.b == pytest.approx(tuned_gains("point_b", "harsh")["b"])
    assert tuned_preset(Scenario("x", conditions={"delay_steps": 2})) == "realistic"


@pytest.mark.slow(seconds=45)
def test_a_small_sweep_on_ray_writes_its_table_and_resumes(tmp_path, capsys):
    pytest.importorskip("ray.tune")
    from wmr_gym.sweeps.gains import sweep_gains

    out = tmp_path / "sweep"
    result = sweep_gains(["nonlinear"], ["ideal"], 3, out, episodes=1, progress=False)
    rows = list(csv.DictReader(open(out / "trials.csv")))
    assert len(rows) == 3 and {r["law"] for r in rows} == {"nonlinear"}
    table = tmp_path / "first.csv"  # the later sweeps into out replace its table
    table.write_text((out / "trials.csv").read_text())
    best = min(rows, key=lambda r: float(r["objective"]))
    gains = result["gains"]["ideal"]["nonlinear"]
    assert gains == {k: float(best[k]) for k in GAIN_SPACES["nonlinear"]}
    # the recorded objective is what the gains give again, in this process
    assert math.isclose(gain_objective("nonlinear", gains, "ideal", episodes=1),
                        float(best["objective"]), rel_tol=1e-12)
    assert json.loads((out / "tuned_gains.json").read_text())["budget"][
        "trials_per_law_and_preset"] == 3
    again = sweep_gains(["nonlinear"], ["ideal"], 3, out, episodes=1, progress=False)
    assert again["gains"] == result["gains"]  # restored from the experiment, no new trials
    assert np.isfinite(float(best["seconds"]))
    # the search starts from the defaults, so the tuned gains never lose to them
    first = next(r for r in rows if r["trial"] == "0")
    assert {k: float(first[k]) for k in GAIN_SPACES["nonlinear"]} == default_gains("nonlinear")
    assert result["objective_m"]["ideal"]["nonlinear"] <= result["default_objective_m"][
        "ideal"]["nonlinear"]
    # a later sweep of another law keeps this one's gains in the same file
    more = sweep_gains(["point_b"], ["ideal"], 2, out, episodes=1, progress=False)
    assert more["gains"]["ideal"]["nonlinear"] == gains
    assert set(more["gains"]["ideal"]) == {"nonlinear", "point_b"}
    assert [s["laws"] for s in more["sweeps"]] == [["nonlinear"], ["nonlinear"], ["point_b"]]
    # the command, resuming that sweep, counts its own search's time, not the file's
    from wmr_gym.cli import main

    capsys.readouterr()
    assert main(["sweep", "gains", "--laws", "point_b", "--conditions", "ideal", "--trials",
                 "2", "--episodes", "1", "--out", str(out)]) == 0
    wall = more["wall_time_s"]["ideal"]["point_b"]
    assert f"({wall:.0f} s of tuning)" in capsys.readouterr().out
    # a sweep that continues this one: its trials first, as they were, then new ones
    cont = sweep_gains(["nonlinear"], ["ideal"], 2, tmp_path / "cont", episodes=1,
                       continue_from=table, progress=False)
    both = list(csv.DictReader(open(tmp_path / "cont" / "trials.csv")))
    assert [r["trial"] for r in both] == ["0", "1", "2", "3", "4"]
    assert both[:3] == rows
    earlier = [{k: r[k] for k in GAIN_SPACES["nonlinear"]} for r in rows]
    assert all({k: r[k] for k in GAIN_SPACES["nonlinear"]} not in earlier for r in both[3:])
    assert cont["objective_m"]["ideal"]["nonlinear"] == min(float(r["objective"])
                                                             for r in both)
    assert cont["budget"]["continued_from"].endswith("first.csv")
    assert cont["trial_seconds"]["ideal"]["nonlinear"] == pytest.approx(
        sum(float(r["seconds"]) for r in both), abs=0.2)
