"""The data files that ship with the package, found through it from any folder.

In a clone, ``wmr_gym/data/`` links to the committed folders (``baselines/report``,
``agents/report``, ``agents/pretrained``, ``agents/hyperparams``, ``baselines/tuning``);
an installed
wheel carries copies of the files the commands read.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

__all__ = ["DATA", "REFERENCE_REPORT", "AGENTS_REPORT", "PRETRAINED", "HYPERPARAMS",
           "TUNED_GAINS", "TUNING", "REFERENCE_RESULTS", "require_file", "shown"]

#: The package's data folder.
DATA = Path(str(files("wmr_gym") / "data"))
#: The committed reference report (``baselines/report``): results of the laws and agents.
REFERENCE_REPORT = DATA / "reference"
#: Its results table, what ``wmr-gym evaluate --policy`` compares with by default.
REFERENCE_RESULTS = REFERENCE_REPORT / "results.csv"
#: The committed agents' report (``agents/report``).
AGENTS_REPORT = DATA / "agents_report"
#: The committed pretrained agents (``agents/pretrained``), one folder each.
PRETRAINED = DATA / "pretrained"
#: The rl-zoo3 hyperparameter files ``ALGO.yml`` (``agents/hyperparams``).
HYPERPARAMS = DATA / "hyperparams"
#: The committed tuned gains of the laws.
TUNED_GAINS = DATA / "tuned_gains.json"
#: The committed trials tables of the gain sweeps (``baselines/tuning``).
TUNING = DATA / "tuning"


def require_file(path: str | Path, what: str) -> Path:
    """``path`` as a Path if it is a file, else ``FileNotFoundError`` ("WHAT: not found at
    PATH")."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{what}: not found at {path}")
    return path


def shown(path: str | Path) -> str:
    """How a file is named in messages and committed configs: ``wmr_gym:data/...`` for
    the package's own data (its absolute path differs by machine), else as given."""
    try:
        return "wmr_gym:data/" + Path(path).resolve().relative_to(DATA.resolve()).as_posix()
    except ValueError:
        pass
    try:
        return "wmr_gym:data/" + Path(path).absolute().relative_to(DATA).as_posix()
    except ValueError:
        return str(path)
