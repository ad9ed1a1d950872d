"""Run the benchmark suites for the analytical baselines (and the pretrained agents).

    .venv/bin/python baselines/report.py [--suites standard caveats robustness posture]
                                         [--policies ...] [--agents DIR ...] [--no-agents]
                                         [--out wmr-gym-report]

The same as ``wmr-gym report`` with this clone's folders as defaults: writes
``report.md`` (tables), PNG figures, ``episode.gif`` (one animated episode),
``results.csv`` and ``posture_results.csv`` (one row per episode) and
``config.json`` (the exact scenarios, gains, agents and versions) into
``--out``: by default ``wmr-gym-report/`` at the clone's root, which git
ignores, so the main job leaves ``git status`` clean. ``--out baselines/report``
(``make reference``) refreshes the committed reference report. The pretrained
agents under ``agents/pretrained/`` are extra rows when the ``rl`` extra is
installed.
"""

import sys
from pathlib import Path

from wmr_gym.cli import main

HERE = Path(__file__).resolve().parent

if __name__ == "__main__":
    sys.exit(main(["report", *sys.argv[1:]], prog="python baselines/report.py",
                  defaults={"out": HERE.parent / "wmr-gym-report",
                            "pretrained": HERE.parent / "agents" / "pretrained"}))
