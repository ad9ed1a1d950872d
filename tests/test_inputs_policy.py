"""Bad policies given to ``wmr-gym evaluate --policy``: one line naming the
module or the policy and what is wrong, exit 2, before any suite runs."""

import re
import sys

import pytest

from wmr_gym.cli import main

HEADER = "import numpy as np\n"

# (module source, what the case is, the message)
CASES = [
    ("def broken(:\n", "a module that does not compile",
     "importing .* raised SyntaxError \\(line 2\\)"),
    ("raise RuntimeError('no robot here')\n", "a module that raises on import",
     "importing .* raised RuntimeError: no robot here"),
    ("class Policy:\n    def __init__(self):\n        raise KeyError('port')\n"
     "    def predict(self, obs, deterministic=True):\n        return obs[:, :2], None\n",
     "a constructor that raises", "Policy\\(\\) raised KeyError"),
    ("class Policy:\n    def predict(self, obs, deterministic=True):\n"
     "        return np.zeros((len(obs), 3)), None\n", "actions of width 3",
     "predict returned actions of shape \\(2, 3\\) for 2 observations; expected \\(2, 2\\)"),
    ("class Policy:\n    def predict(self, obs, deterministic=True):\n"
     "        return np.zeros((2, len(obs) + 1)), None\n", "a transposed batch",
     "predict returned actions of shape \\(2, 3\\)"),
    ("class Policy:\n    def predict(self, obs, deterministic=True):\n"
     "        return np.zeros(2 * len(obs)), None\n", "a flat batch",
     "predict returned actions of shape \\(4,\\)"),
    ("class Policy:\n    def predict(self, obs, deterministic=True):\n"
     "        return np.full((len(obs), 2), 'go'), None\n", "actions that are strings",
     "predict returned <U2 actions, not real numbers"),
    ("class Policy:\n    def predict(self, obs, deterministic=True):\n"
     "        raise ZeroDivisionError('gain / 0')\n", "a predict that raises",
     "predict raised ZeroDivisionError on its first observations: gain / 0"),
    ("def Policy(env):\n    return 3\n", "a factory returning no policy",
     "policy 'Policy': the factory returned a int with no predict"),
    ("def Policy(env):\n    raise OSError('no port')\n", "a factory that raises",
     "policy 'Policy': building it for the env raised OSError: no port"),
]


@pytest.mark.parametrize("k", range(len(CASES)))
def test_a_bad_policy_is_refused_in_one_line_before_the_suites(tmp_path, monkeypatch, capsys,
                                                                 refusal, k):
    source, given, match = CASES[k]
    module = f"user_policy_{k}"
    (tmp_path / f"{module}.py").write_text(HEADER + source)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", list(sys.path))
    with pytest.raises(SystemExit) as info:
        main(["evaluate", "--policy", f"{module}:Policy", "--suites", "caveats",
              "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert info.value.code == 2 and len(err) >= 1, err
    refusal.record("wmr-gym evaluate --policy", given, err[-1])
    assert re.search(match, err[-1]), err[-1]
    assert not (tmp_path / "wmr-gym-evaluation").exists()
    sys.modules.pop(module, None)
