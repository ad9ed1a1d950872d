"""Bad tuned-gains files: refused before any work, naming the file, the preset,
the law and the gain; ``wmr-gym report`` refuses one before its suites start."""

import json

import pytest

from wmr_gym.cli import main
from wmr_gym.controllers import gains
from wmr_gym.controllers.gains import check_gains_file, tuned_gains
from wmr_gym.evaluation import report

COMMITTED = json.loads(gains.TUNED_GAINS.read_text())


def _with(section):
    return json.dumps({**COMMITTED, "gains": section})


def _gains(preset="harsh", law="point_b", **changes):
    g = json.loads(json.dumps(COMMITTED["gains"]))
    g[preset][law].update(changes)
    return g


CASES = [
    ("{", "cut JSON", "not a readable gains file \\(JSONDecodeError"),
    ("", "an empty file", "not a readable gains file"),
    ("[1, 2]", "a list", "expected a JSON object with a 'gains' object"),
    ('{"gains": [1]}', "gains a list", "expected a JSON object with a 'gains' object"),
    (_with({"windy": {}}), "an unknown preset", "gains.windy: unknown conditions preset"),
    (_with({"harsh": [1]}), "a preset that is a list", "gains.harsh: expected an object of laws"),
    (_with({"harsh": {"pid": {}}}), "an unknown law", "gains.harsh.pid: unknown law"),
    (_with({"harsh": {"point_b": 3}}), "a law that is a number",
     "gains.harsh.point_b: expected an object of gains"),
    (_with(_gains(kp=1.0)), "an unknown gain", "gains.harsh.point_b.kp: unknown gain"),
    (_with(_gains(k1="fast")), "a gain that is a string",
     "gains.harsh.point_b.k1: must be a positive number, got 'fast'"),
    (_with(_gains(k1=None)), "a gain that is null",
     "gains.harsh.point_b.k1: must be a positive number, got None"),
    (_with(_gains(k1=float("nan"))), "a gain that is NaN",
     "gains.harsh.point_b.k1: must be a positive number, got nan"),
    (_with(_gains(k1=-1.0)), "a negative gain", "gains.harsh.point_b.k1: must be a positive"),
    (_with(_gains(k1=True)), "a gain that is true", "gains.harsh.point_b.k1: must be a positive"),
]


@pytest.mark.parametrize("text, given, match", CASES)
def test_a_bad_gains_file_is_named(tmp_path, refusal, text, given, match):
    path = tmp_path / "tuned_gains.json"
    path.write_text(text)
    message = refusal("tuned-gains file", given, lambda: check_gains_file(path), match)
    assert str(path) in message
    with pytest.raises(ValueError, match=match):
        tuned_gains("point_b", "harsh", path)


def test_the_committed_file_is_valid():
    assert set(check_gains_file()["gains"]) == {"ideal", "realistic", "harsh"}


def test_the_report_refuses_a_bad_gains_file_before_its_suites(tmp_path, monkeypatch, capsys,
                                                               refusal):
    path = tmp_path / "tuned_gains.json"
    path.write_text(_with(_gains(k1="fast")))
    monkeypatch.setattr(gains, "TUNED_GAINS", path)
    monkeypatch.setattr(report, "TUNED_GAINS", path)
    monkeypatch.setattr(report, "run_suite", lambda *a, **k: pytest.fail("a suite started"))
    with pytest.raises(SystemExit) as info:
        main(["report", "--no-agents", "--suites", "caveats", "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert info.value.code == 2 and "gains.harsh.point_b.k1: must be a positive" in err, err
    refusal.record("wmr-gym report", "a gains file with a string gain", err)
    path.write_text(_with({p: v for p, v in COMMITTED["gains"].items() if p != "harsh"}))
    with pytest.raises(SystemExit):
        main(["report", "--no-agents", "--suites", "standard", "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "has no gains of" in err and "'harsh'" in err, err
    refusal.record("wmr-gym report", "a gains file without a preset the suites use", err)
    assert not (tmp_path / "r").exists()
