"""Aggregate statistics against closed forms and scipy's own tests."""

import numpy as np
import pytest
from scipy.stats import mannwhitneyu

from wmr_gym.evaluation.statistics import (
    iqm,
    iqm_difference_ci,
    normalized_scores,
    performance_profile,
    probability_of_improvement,
    strata,
    stratified_iqm_ci,
)
from wmr_gym.evaluation.stats_report import aggregate_table


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm(np.arange(1, 9)) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert iqm([1, 1, 1, 100]) == pytest.approx(1.0)  # an outlier does not move it


def test_stratified_ci_brackets_the_iqm_and_shrinks_with_data():
    rng = np.random.default_rng(0)
    small = [rng.normal(1, 0.2, 8) for _ in range(4)]
    large = [rng.normal(1, 0.2, 64) for _ in range(16)]
    p1, lo1, hi1 = stratified_iqm_ci(small)
    p2, lo2, hi2 = stratified_iqm_ci(large)
    assert lo1 <= p1 <= hi1 and lo2 <= p2 <= hi2
    assert hi2 - lo2 < 0.5 * (hi1 - lo1)
    assert stratified_iqm_ci(small, seed=3) == stratified_iqm_ci(small, seed=3)
    with pytest.raises(ValueError, match="2 values"):
        stratified_iqm_ci([np.ones(1)])


def test_probability_of_improvement_is_mann_whitney_per_stratum():
    rng = np.random.default_rng(1)
    xs = [rng.normal(0, 1, 12) for _ in range(3)]
    ys = [rng.normal(0.5, 1, 9) for _ in range(3)]
    expected = np.mean([mannwhitneyu(y, x).statistic / (x.size * y.size)
                        for x, y in zip(xs, ys, strict=True)])
    p, lo, hi = probability_of_improvement(xs, ys)
    assert p == pytest.approx(expected) and lo <= p <= hi
    assert probability_of_improvement([np.arange(4.0)], [np.arange(4.0) + 10])[0] == 1.0
    assert probability_of_improvement([np.ones(4)], [np.ones(4)])[0] == 0.5  # ties: a half


def test_iqm_difference_of_a_shift():
    rng = np.random.default_rng(2)
    ys = [rng.normal(1, 0.1, 32) for _ in range(8)]
    xs = [y - 0.3 for y in ys]
    d, lo, hi = iqm_difference_ci(xs, ys)
    assert d == pytest.approx(-0.3) and lo < -0.2 and hi < 0  # better beyond the noise


def test_profiles_and_normalized_scores_closed_forms():
    np.testing.assert_allclose(performance_profile([0.1, 0.2, 0.4, 0.8], [0.05, 0.2, 1.0]),
                               [0.0, 0.5, 1.0])
    np.testing.assert_allclose(normalized_scores([2.0, 0.5, 0.25], 2.0, 0.5), [0, 100, 116.66666],
                               rtol=1e-6)
    with pytest.raises(ValueError, match="zero"):
        normalized_scores([1.0], 0.5, 1.0)


def test_aggregate_table_anchors_open_loop_and_best_law():
    rng = np.random.default_rng(3)
    rows = []
    for cond in ("ideal", "harsh"):
        for sc in range(4):
            for ep in range(8):
                for policy, level in (("feedforward", 2.0), ("law_a", 0.3), ("law_b", 0.2),
                                      ("agent", 0.1)):
                    rows.append({"policy": policy, "scenario": f"s{sc}/{cond}",
                                 "conditions": cond, "episode": ep,
                                 "position_rmse": level * (1 + 0.1 * rng.random())})
    table = aggregate_table(rows, ["feedforward", "law_a", "law_b", "agent"],
                            ["law_a", "law_b"])
    by = {(r["conditions"], r["policy"]): r for r in table}
    assert by[("ideal", "law_b")]["best_law"] == "law_b"
    assert by[("ideal", "law_b")]["score"][0] == pytest.approx(100, abs=5)
    assert by[("ideal", "feedforward")]["score"][0] == pytest.approx(0, abs=5)
    assert by[("harsh", "agent")]["score"][0] > 100
    assert by[("harsh", "agent")]["improvement"][0] == 1.0
    assert by[("harsh", "agent")]["difference"][2] < 0
    assert len(strata(rows, "agent", "position_rmse", {"conditions": "harsh"})) == 4


def test_seed_table_has_each_runs_iqm_and_counts_runs_better_than_the_best_law():
    from wmr_gym.evaluation.harness import policy_group, policy_groups
    from wmr_gym.evaluation.stats_report import seed_table

    assert [policy_group(n) for n in ("ppo_s0", "ppo_s12", "ppo_posture", "ppo_posture_s1",
                                      "point_b_tuned", "sac")] == [
        "ppo", "ppo", "ppo_posture", "ppo_posture", "point_b_tuned", "sac"]
    assert policy_groups(["law", "ppo_s1", "sac_s0", "ppo_s0"]) == {
        "law": ["law"], "ppo": ["ppo_s1", "ppo_s0"], "sac": ["sac_s0"]}
    rows = []
    levels = {"law": 0.2, "ppo_s0": 0.1, "ppo_s1": 0.15, "ppo_s2": 0.3, "sac_s0": 0.5}
    for policy, level in levels.items():
        for sc in range(3):
            for ep in range(4):  # a constant per run: its IQM is the level
                rows.append({"policy": policy, "scenario": f"s{sc}", "conditions": "harsh",
                             "episode": ep, "position_rmse": level})
    members = {"law": ["law"], "ppo": ["ppo_s0", "ppo_s1", "ppo_s2"], "sac": ["sac_s0"]}
    (row,) = seed_table(rows, members, ["law"])  # one run of sac: no spread to show
    assert row["policy"] == "ppo" and row["best_law"] == "law"
    assert row["iqm_per_run"] == pytest.approx([0.1, 0.15, 0.3])
    assert row["mean"] == pytest.approx(0.55 / 3)
    assert row["sd"] == pytest.approx(np.std([0.1, 0.15, 0.3], ddof=1))
    assert row["runs_better"] == 2
    # a report of the open loop and agents only (``--policies feedforward``) has no law to
    # count runs against: no table, where it raised on an empty min() after every suite ran
    assert seed_table(rows, members, []) == []
