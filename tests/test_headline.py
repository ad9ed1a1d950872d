"""The headline statistic (wmr_gym.evaluation.headline): one definition of the best law
and of a verdict, shared by the report and the README."""

import numpy as np

from wmr_gym.evaluation.headline import headline, headline_lines, headline_table


def _rows(values, conditions="harsh", scenarios=4, episodes=16, seed=0):
    rng = np.random.default_rng(seed)
    return [{"suite": "standard", "policy": p, "conditions": conditions,
             "scenario": f"s{k}", "position_rmse": float(v * rng.uniform(0.9, 1.1))}
            for p, v in values.items() for k in range(scenarios) for _ in range(episodes)]


def test_the_best_law_is_the_best_of_every_gain_set_and_the_agents_seeds_pool():
    rows = _rows({"feedforward": 0.01, "kanayama": 0.20, "nonlinear_tuned": 0.25,
                  "ppo_s0": 0.10, "ppo_s1": 0.12, "sac_s0": 0.30})
    (e,) = headline(rows)
    # the open loop is no law to beat; a default-gain law beats a tuned one here
    assert e["best_law"] == "kanayama" and e["agent"] == "ppo"
    assert e["verdict"] == "better" and e["difference"][2] < 0
    assert 0.10 < e["agent_iqm"][0] < 0.12 and e["ratio"] < 1


def test_a_difference_within_the_noise_is_on_par_and_a_loss_is_worse():
    (par,) = headline(_rows({"kanayama": 0.20, "ppo_s0": 0.201}, episodes=4))
    assert par["verdict"] == "on par"
    (worse,) = headline(_rows({"kanayama": 0.20, "ppo_s0": 0.30}))
    assert worse["verdict"] == "worse" and worse["difference"][1] > 0


def test_the_summary_and_the_table_say_the_same():
    rows = [*_rows({"kanayama": 0.2, "ppo_s0": 0.1}, "harsh"),
            *_rows({"point_b": 0.05, "ppo_s0": 0.1}, "ideal")]
    entries = headline(rows)
    assert [e["conditions"] for e in entries] == ["ideal", "harsh"]
    lines, table = headline_lines(entries), headline_table(entries)
    assert len(lines) == 3 and "**worse**" in lines[0] and "**better**" in lines[1]
    assert "**worse**" in table[2] and "**better**" in table[3]


def test_mpc_is_the_reference_row_not_the_best_law():
    """Nonlinear MPC beats every law here, yet the best law is chosen among the laws;
    the best MPC variant is shown beside it."""
    rows = []
    for policy, scale in (("kanayama", 1.0), ("nonlinear", 1.2), ("nmpc", 0.5),
                          ("nmpc_aware", 0.4), ("ppo_s0", 0.3)):
        for k in range(16):
            rows.append({"suite": "standard", "policy": policy, "conditions": "harsh",
                         "scenario": f"s{k % 2}", "position_rmse": scale * (1 + k)})
    (entry,) = headline(rows)
    assert entry["best_law"] == "kanayama" and entry["mpc"] == "nmpc_aware"
    assert entry["verdict"] == "better"
    table = headline_table([entry])
    assert table[0].endswith("best MPC (reference) | its IQM [m] |")
    assert "| nmpc_aware |" in table[2]
    assert "Nonlinear MPC (reference row): `nmpc_aware`" in headline_lines([entry])[0]


def test_on_par_reads_on_par_with():
    (par,) = headline(_rows({"kanayama": 0.20, "ppo_s0": 0.201}, episodes=4))
    assert "**on par** with the best law" in headline_lines([par])[0]


def test_the_holdout_headline_reads_its_own_suite_and_chooses_its_own_best_law():
    standard = _rows({"kanayama": 0.20, "point_b": 0.30, "ppo_s0": 0.10})
    held = [{**r, "suite": "holdout"} for r in _rows({"kanayama": 0.20, "point_b": 0.15,
                                                      "ppo_s0": 0.18})]
    (std,) = headline([*standard, *held])
    (out,) = headline([*standard, *held], suite="holdout")
    assert std["best_law"] == "kanayama" and std["verdict"] == "better"
    assert out["best_law"] == "point_b" and out["verdict"] == "worse"
    assert headline(standard, suite="holdout") == []
