"""Bad outputs given to ``wmr-gym sweep gains``: a file of the user's at the gains
file or the trials table is refused before Ray starts, and never overwritten."""

import csv
import json
import shutil
from pathlib import Path

import pytest

from wmr_gym.sweeps.gains import check_sweep_outputs

ROOT = Path(__file__).resolve().parents[1]


def test_a_users_file_is_never_overwritten(tmp_path, refusal):
    notes = tmp_path / "notes.json"
    notes.write_text('{"my": "notes"}')
    refusal("wmr_gym.sweeps.gains", "gains_file: a JSON file of the user's",
            lambda: check_sweep_outputs(tmp_path / "out", notes),
            "--gains-file: .*notes.json is not a gains file of `wmr-gym sweep gains`")
    out = tmp_path / "out"
    out.mkdir()
    (out / "trials.csv").write_text("my,own,table\n")
    refusal("wmr_gym.sweeps.gains", "out: a folder with a trials.csv of the user's",
            lambda: check_sweep_outputs(out), "--out: .*trials.csv is not a trials file")
    (out / "trials.csv").unlink()
    (out / "tuned_gains.json").write_text("[1, 2]")
    refusal("wmr_gym.sweeps.gains", "out: a folder with a tuned_gains.json of the user's",
            lambda: check_sweep_outputs(out), "--out: .*tuned_gains.json is not a gains file")
    refusal("wmr_gym.sweeps.gains", "gains_file: in a missing folder",
            lambda: check_sweep_outputs(out, tmp_path / "none" / "g.json"), "no folder")
    assert notes.read_text() == '{"my": "notes"}'


def test_earlier_outputs_of_a_sweep_are_accepted(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    shutil.copy(ROOT / "baselines" / "tuning" / "trials.csv", out / "trials.csv")
    shutil.copy(ROOT / "wmr_gym" / "data" / "tuned_gains.json", out / "tuned_gains.json")
    assert check_sweep_outputs(out) == (out / "tuned_gains.json", out / "trials.csv")
    assert json.loads((out / "tuned_gains.json").read_text())["gains"]


def test_the_command_refuses_before_ray_starts(tmp_path, capsys, refusal):
    pytest.importorskip("ray")
    from wmr_gym.cli import main

    notes = tmp_path / "notes.json"
    notes.write_text("{}")
    with pytest.raises(SystemExit) as info:
        main(["sweep", "gains", "--trials", "1", "--out", str(tmp_path / "o"),
              "--gains-file", str(notes)])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert info.value.code == 2 and "not overwritten" in err, err
    refusal.record("wmr-gym sweep gains", "--gains-file a file of the user's", err)
    assert notes.read_text() == "{}" and not (tmp_path / "o").exists()


def test_a_training_sweeps_table_never_overwrites_a_users_file(tmp_path, refusal):
    from wmr_gym.sweeps.training import COLUMNS, check_table

    mine = tmp_path / "seeds.csv"
    mine.write_text("my,own,table\n")
    refusal("wmr_gym.sweeps.training", "out: a folder with a seeds.csv of the user's",
            lambda: check_table(mine), "--out: .*seeds.csv is not a table of `wmr-gym sweep`")
    assert mine.read_text() == "my,own,table\n"
    mine.write_text(",".join(COLUMNS) + "\n")
    check_table(mine)  # an earlier sweep's table is replaced
    check_table(tmp_path / "new.csv")


@pytest.mark.parametrize("evaluation, match", [
    ({"eval_every": 10}, r"evaluation: unknown keys \['eval_every'\]"),
    ({"eval_freq": 0}, "evaluation.eval_freq: must be an integer >= 1"),
    ({"eval_first": -5}, "evaluation.eval_first: must be an integer >= 1"),
    ({"eval_episodes": 2.5}, "evaluation.eval_episodes: must be an integer >= 1"),
    ({"time_to_beat": "no"}, "evaluation.time_to_beat: must be True or False"),
])
def test_a_bad_evaluation_mapping_is_named_before_any_run(tmp_path, evaluation, match):
    pytest.importorskip("stable_baselines3")
    from wmr_gym.sweeps.training import sweep_hyperparams, sweep_seeds

    conf = ROOT / "agents" / "hyperparams" / "ppo.yml"
    runs, out = tmp_path / "runs", tmp_path / "out"
    with pytest.raises(ValueError, match=match):
        sweep_seeds({"ppo": [0]}, {"ppo": None}, {"ppo": conf}, runs, out,
                    evaluation=evaluation)
    with pytest.raises(ValueError, match=match):
        sweep_hyperparams("ppo", 1, None, conf, runs, out, evaluation=evaluation)
    assert not runs.exists() and not out.exists()


def _trials_table(path, rows):
    """A trials table of ``wmr-gym sweep gains`` with ``rows`` of the nonlinear law."""
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, ["conditions", "law", "trial", "b", "objective",
                                     "seconds", "zeta"])
        writer.writeheader()
        writer.writerows(rows)
    return path


def test_a_search_is_continued_only_from_trials_measured_on_its_objective(tmp_path, refusal):
    from wmr_gym.sweeps.gains import earlier_trials, gain_objective

    good = {"b": 2.0, "zeta": 0.7}
    objective = gain_objective("nonlinear", good, "ideal", episodes=1)
    row = {"conditions": "ideal", "law": "nonlinear", "trial": 0, **good,
           "objective": objective, "seconds": 0.5}
    table = _trials_table(tmp_path / "t.csv", [row, {**row, "trial": 1, "b": 3.0,
                                                     "objective": 2 * objective}])
    found = earlier_trials(table, ["nonlinear"], ["ideal"], episodes=1)
    assert [r["b"] for r in found[("nonlinear", "ideal")]] == [2.0, 3.0]
    refusal("wmr_gym.sweeps.gains", "continue_from: a law the table does not hold",
            lambda: earlier_trials(table, ["point_b"], ["ideal"], episodes=1),
            "--continue-from: .*t.csv has no trials of point_b under ideal")
    refusal("wmr_gym.sweeps.gains", "continue_from: trials measured with other episodes",
            lambda: earlier_trials(table, ["nonlinear"], ["ideal"], episodes=2),
            "the best trial of nonlinear under ideal measures .* recorded")
    out_of_bounds = _trials_table(tmp_path / "o.csv", [{**row, "b": 100.0}])
    refusal("wmr_gym.sweeps.gains", "continue_from: a gain outside its bounds",
            lambda: earlier_trials(out_of_bounds, ["nonlinear"], ["ideal"], episodes=1),
            r"trial 0: b = 100.0 outside its bounds \[0.5, 60.0\]")
    gap = _trials_table(tmp_path / "g.csv", [row, {**row, "trial": 2}])
    refusal("wmr_gym.sweeps.gains", "continue_from: trials with a gap in their numbers",
            lambda: earlier_trials(gap, ["nonlinear"], ["ideal"], episodes=1),
            r"not numbered 0 \.\. 1")
    mine = tmp_path / "mine.csv"
    mine.write_text("my,own,table\n")
    refusal("wmr_gym.sweeps.gains", "continue_from: a table of the user's",
            lambda: earlier_trials(mine, ["nonlinear"], ["ideal"]),
            "--continue-from: .*mine.csv is not a trials table")


def test_the_command_refuses_a_bad_table_to_continue_before_ray_starts(tmp_path, capsys,
                                                                      refusal):
    pytest.importorskip("ray")
    from wmr_gym.cli import main

    with pytest.raises(SystemExit) as info:
        main(["sweep", "gains", "--laws", "point_b", "--conditions", "ideal",
              "--out", str(tmp_path / "o"), "--continue-from",
              str(ROOT / "baselines" / "tuning" / "trials_posture.csv")])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert info.value.code == 2 and "has no trials of point_b under ideal" in err, err
    refusal.record("wmr-gym sweep gains", "--continue-from a table without the law", err)
    assert not (tmp_path / "o").exists()
