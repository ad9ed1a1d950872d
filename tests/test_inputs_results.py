"""Bad results tables and report folders given to ``evaluate --reference`` and
``leaderboard``: refused naming the file, the line and the column."""

import csv
import shutil

import pytest

from wmr_gym.cli import main
from wmr_gym.core.package_data import REFERENCE_REPORT
from wmr_gym.evaluation.compare import read_results
from wmr_gym.evaluation.leaderboard import leaderboard_markdown


def _table(tmp_path, edit=None, text=None):
    path = tmp_path / "results.csv"
    with (REFERENCE_REPORT / "results.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))[:6]
    if edit is not None:
        edit(rows[2])
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    if text is not None:
        path.write_bytes(text(path.read_bytes()))
    return path


CSV_CASES = [
    (lambda r: r.update(position_rmse="nan"), None, "NaN in position_rmse",
     r"results.csv: line 4, column position_rmse: NaN"),
    (lambda r: r.update(position_rmse="fast"), None, "a word in position_rmse",
     r"results.csv: line 4, column position_rmse: not a number \('fast'\)"),
    (lambda r: r.update(seed=""), None, "a blank seed",
     r"results.csv: line 4, column seed: not a number"),
    (None, lambda b: b[: len(b) // 2 + 7], "a file cut mid-row",
     r"results.csv: line \d+: too few cells .* \(the file may be cut\)"),
    (None, lambda b: bytes(range(256)) * 4, "a binary file",
     r"results.csv: not a readable results table"),
    (None, lambda b: b"", "an empty file", r"results.csv: not a wmr-gym results table"),
]


@pytest.mark.parametrize("edit, text, given, match", CSV_CASES)
def test_a_bad_results_table_names_file_line_and_column(tmp_path, refusal, edit, text, given,
                                                         match):
    path = _table(tmp_path, edit, text)
    refusal("results table", given, lambda: read_results(path), match)


def _report_folder(tmp_path, config_text):
    folder = tmp_path / "report"
    folder.mkdir()
    shutil.copy(REFERENCE_REPORT / "results.csv", folder / "results.csv")
    (folder / "config.json").write_text(config_text)
    return folder


@pytest.mark.parametrize("config, given, match", [
    ("[1, 2]", "config.json a list", "config.json: expected a JSON object, got list"),
    ("{cut", "config.json cut", "config.json: not a readable report config"),
    ('{"command": 3}', "command a number", "'command' must be a string, got int"),
])
def test_the_leaderboard_names_a_bad_report_config(tmp_path, refusal, config, given, match):
    folder = _report_folder(tmp_path, config)
    refusal("leaderboard", given, lambda: leaderboard_markdown([folder]), match)


def test_the_leaderboard_command_refuses_in_one_line_and_writes_nothing(tmp_path, capsys,
                                                                        refusal):
    folder = _report_folder(tmp_path, "[1, 2]")
    out = tmp_path / "LEADERBOARD.md"
    with pytest.raises(SystemExit) as info:
        main(["leaderboard", str(folder), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert info.value.code == 2 and "expected a JSON object" in err and not out.exists()
    refusal.record("wmr-gym leaderboard", "a report whose config.json is a list", err)
    notes = tmp_path / "notes.md"
    notes.write_text("my notes")
    with pytest.raises(SystemExit):
        main(["leaderboard", "--out", str(notes)])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "not a leaderboard page; not overwritten" in err and notes.read_text() == "my notes"
    refusal.record("wmr-gym leaderboard", "--out a file of the user's", err)
