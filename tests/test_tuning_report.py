"""The gain sweeps' convergence section: best-so-far, the last half's gain, the verdict."""

import pytest

from wmr_gym.controllers.gains import check_gains_file
from wmr_gym.core.package_data import TUNING
from wmr_gym.evaluation.tuning_report import (
    convergence,
    convergence_md,
    fig_convergence,
    in_use_summary,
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


def test_the_searches_whose_gains_are_committed_are_told_apart():
    def rows(law, cond, objectives, b0=1.0):
        return [{**r, "gains": {"b": b0 + r["trial"]}} for r in _rows(law, cond, objectives)]

    earlier = rows("point_b", "harsh", [0.5, 0.3, 0.2, 0.25])  # best: trial 2, b = 3
    continued = [*earlier, *[{**r, "trial": r["trial"] + 4}
                             for r in rows("point_b", "harsh", [0.4, 0.199, 0.3, 0.3], b0=5.0)]]
    committed = {"harsh": {"point_b": {"b": 6.0}}}  # the continued search's trial 5
    (old,) = convergence(earlier, committed)
    (new,) = convergence(continued, committed)
    assert not old["in_use"] and new["in_use"] and new["trials"] == 8
    assert convergence(earlier)[0]["in_use"] is None  # no committed gains given
    table = convergence_md({"trials": earlier, "cont": continued}, committed)
    assert table[0].endswith("| gains in use |")
    assert table[2].endswith("| – |") and table[3].endswith("| yes |")
    # 0.2 at half, 0.199 at the end: half a percent, converged
    assert in_use_summary({"trials": earlier, "cont": continued}, committed) == (
        "Of the 1 searches whose gains are in use, 1 converged.")
    assert "not: point_b harsh (33.3 %)" in in_use_summary(
        {"trials": earlier}, {"harsh": {"point_b": {"b": 3.0}}})
    # a continuation that found nothing better: both searches have the gains, the longer
    # one counts, whichever sweep's name comes first
    flat = [*earlier, *[{**r, "trial": r["trial"] + 4, "objective": 0.3}
                        for r in rows("point_b", "harsh", [0.4] * 4, b0=5.0)]]
    for names in (("a", "b"), ("b", "a")):
        assert in_use_summary(dict(zip(names, (flat, earlier), strict=True)),
                              {"harsh": {"point_b": {"b": 3.0}}}).endswith("1 converged.")


def test_every_committed_gain_comes_from_a_committed_search():
    sweeps = {p.stem: read_trials(p) for p in sorted(TUNING.glob("*.csv"))}
    committed = check_gains_file()["gains"]
    used = {(c["law"], c["conditions"]) for rows in sweeps.values()
            for c in convergence(rows, committed) if c["in_use"]}
    assert used == {(law, cond) for cond, laws in committed.items() for law in laws}


def test_the_figure_draws_the_search_in_use_of_each_law_once(tmp_path, monkeypatch):
    import wmr_gym.evaluation.tuning_report as tuning_report

    drawn = {}
    monkeypatch.setattr(tuning_report, "save_figure", lambda fig, path: drawn.update(
        {path: [(line.get_label(), len(line.get_xdata())) for ax in fig.axes
                for line in ax.get_lines()]}))
    earlier = [{**r, "gains": {"b": 1.0 + r["trial"]}}
               for r in _rows("point_b", "harsh", [0.5, 0.3, 0.2, 0.25])]
    continued = [*earlier, *[{**r, "trial": r["trial"] + 4, "gains": {"b": 9.0}}
                             for r in _rows("point_b", "harsh", [0.4, 0.3, 0.3, 0.3])]]
    sweeps = {"trials": earlier, "cont": continued}
    fig_convergence(sweeps, tmp_path / "in_use.png", committed={"harsh": {"point_b": {"b": 3.0}}})
    assert drawn[tmp_path / "in_use.png"] == [("point_b", 8)]  # the longer search, once
    fig_convergence(sweeps, tmp_path / "all.png")
    assert sorted(drawn[tmp_path / "all.png"]) == [("point_b (cont)", 8), ("point_b (trials)", 4)]
