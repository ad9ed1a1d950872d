"""Every number the ``wmr-gym`` command takes is checked by argparse before any
work: each option is tried with values out of its range, found from the parser
itself (a new option is tried without a new line here)."""

import pytest

from wmr_gym.cli import build_parser, main

# the smallest arguments that let each subcommand parse
BASE = {"report": ["--no-agents"], "evaluate": ["--policy", "m:x"], "train": ["--algo", "ppo"],
        "export": ["agent_dir"], "leaderboard": [], "bench": [], "sweep": ["gains"]}
BAD = {"whole number >= 1": ["0", "-5", "1.5", "many"], "whole number >= 0": ["-1", "x"],
       "positive number": ["0", "-1", "nan", "inf", "fast"]}


def _numeric_options():
    parser = build_parser()
    for command, sub in parser.subcommands.items():
        for action in sub._actions:
            kind = getattr(action.type, "__name__", "")
            if kind in BAD and action.option_strings:
                for value in BAD[kind]:
                    yield command, action.option_strings[0], value


CASES = list(_numeric_options())


def test_every_numeric_option_has_a_checked_type():
    """No option reads a bare int or float: each one's range is stated."""
    for command, sub in build_parser().subcommands.items():
        for action in sub._actions:
            assert action.type not in (int, float), (command, action.option_strings)
    assert {c for c, _, _ in CASES} >= {"report", "evaluate", "train", "export", "bench",
                                        "sweep"}


@pytest.mark.parametrize("command, option, value", CASES)
def test_a_number_out_of_range_is_refused_in_one_line(capsys, refusal, command, option, value):
    with pytest.raises(SystemExit) as info:
        main([command, *BASE[command], f"{option}={value}"])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert info.value.code == 2 and f"argument {option}: must be" in err, err
    assert repr(value) in err or value in err, err
    refusal.record(f"wmr-gym {command}", f"{option} {value}", err)
