"""The accuracy-compute frontier: IQM per preset against the median decision time."""

import numpy as np

from wmr_gym.evaluation.frontier import frontier, frontier_md


def _rows():
    rows = []
    for policy, us, scale in (("slow_and_good", 500.0, 0.5), ("fast", 5.0, 1.0),
                              ("ppo_s0", 50.0, 0.8), ("ppo_s1", 70.0, 0.8)):
        for c in ("ideal", "realistic", "harsh"):
            for sc in ("a", "b"):
                for e in range(8):
                    rows.append({"suite": "standard", "policy": policy, "conditions": c,
                                 "scenario": f"{sc}/{c}", "position_rmse": scale * (1 + e),
                                 "compute_us": us + e})
    rows.append({"suite": "caveats", "policy": "fast", "conditions": "ideal",
                 "scenario": "x", "position_rmse": 99.0, "compute_us": 1e9})
    return rows


def test_the_frontier_pools_seeds_and_sorts_by_decision_time():
    entries = frontier(_rows())
    assert [e["policy"] for e in entries] == ["fast", "ppo", "slow_and_good"]
    fast = entries[0]
    assert fast["compute_us"] == np.median(5.0 + np.arange(8))  # the caveats row left out
    iqm = np.mean(np.sort(np.tile(1.0 + np.arange(8), 2))[4:12])  # the middle half
    assert abs(fast["ideal"][0] - iqm) < 1e-12 and fast["ideal"][1] <= iqm <= fast["ideal"][2]
    assert abs(entries[2]["harsh"][0] - 0.5 * iqm) < 1e-12


def test_the_section_writes_its_table_and_figure(tmp_path):
    lines = frontier_md(tmp_path, _rows())
    assert (tmp_path / "frontier.png").stat().st_size > 0
    table = [ln for ln in lines if ln.startswith("| ")]
    assert table[0].startswith("| policy | decision [us] | ideal | realistic | harsh")
    assert table[1].startswith("| fast | 8.5 |")
    assert frontier_md(tmp_path, []) == []
