"""The gain sweeps' convergence section: best-so-far, the last half's gain, the verdict."""

import pytest

from wmr_gym.core.package_data import TUNING
from wmr_gym.evaluation.tuning_report import (
    convergence,
    convergence_md,
    fig_convergence,
    of_unit,
    read_trials,
)


def _rows(law, cond, objectives):
    return [{"law": law, "conditions": cond, "trial": k, "objective": v, "seconds": 0.5}
            for k, v in enumerate(objectives)]


def test_a_search_that_still_improves_in_its_last_half_has_not_converged():
    rows = [*_rows("kanayama", "harsh", [0.5, 0.3, 0.4, 0.30, 0.2, 0.25, 0.35, 0.1]),
            *_rows("point_b", "harsh", [0.5, 0.2, 0.3, 0.4, 0.199, 0.3, 0.3, 0.3])]
    k, p = convergence(rows)
    # best after 4 trials 0.3, at the end 0.1: the last half gained two thirds
    assert (k["trials"], k["best_half"], k["best"]) == (8, 0.3, 0.1)
    assert k["last_half_gain"] == pytest.approx(2 / 3) and not k["converged"]
    assert k["compute_s"] == 4.0
    # 0.2 -> 0.199: half a percent
    assert p["last_half_gain"] == pytest.approx(0.005) and p["converged"]
    table = convergence_md({"trials": rows})
    assert len(table) == 4 and "| **no** |" in table[2] and "| yes |" in table[3]


def test_posture_laws_are_shown_in_seconds_and_plotted_apart(tmp_path):
    rows = [*_rows("kanayama", "harsh", [0.5, 0.3]), *_rows("polar_2dir", "harsh", [30.0, 12.5])]
    table = convergence_md({"mixed": rows})
    assert "| 0.3 m |" in table[2] and "| 12.5 s |" in table[3]
    assert of_unit({"mixed": rows, "tracking": rows[:2]}, "s") == {"mixed": rows[2:]}
    fig_convergence(of_unit({"mixed": rows}, "s"), tmp_path / "p.png", "s")
    assert (tmp_path / "p.png").stat().st_size > 5_000


def test_the_committed_sweeps_read_and_plot(tmp_path):
    sweeps = {p.stem: read_trials(p) for p in sorted(TUNING.glob("*.csv"))}
    assert "trials" in sweeps and len(sweeps["trials"]) >= 40
    fig_convergence(sweeps, tmp_path / "tuning.png")
    assert (tmp_path / "tuning.png").stat().st_size > 10_000


def test_a_table_that_is_not_a_sweeps_is_named(tmp_path):
    bad = tmp_path / "t.csv"
    bad.write_text("law,conditions,trial\nkanayama,harsh,zero\n")
    with pytest.raises(ValueError, match="t.csv: not a trials table"):
        read_trials(bad)
