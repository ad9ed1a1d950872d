"""Run the benchmark suites for the analytical baselines (and the pretrained agents).

    .venv/bin/python baselines/report.py [--suites standard caveats robustness]
                                         [--policies ...] [--agents DIR ...] [--no-agents]
                                         [--out baselines/report]

The same as ``wmr-gym report`` with this clone's folders as defaults: writes
``report.md`` (tables), PNG figures, ``episode.gif`` (one animated episode),
``results.csv`` (one row per episode) and ``config.json`` (the exact
scenarios, gains, agents and versions) into ``--out`` (default
``baselines/report``). The pretrained agents under ``agents/pretrained/`` are
extra rows when the ``rl`` extra is installed.
"""

import sys
from pathlib import Path

from wmr_gym.cli import main

HERE = Path(__file__).resolve().parent

if __name__ == "__main__":
    sys.exit(main(["report", *sys.argv[1:]], prog="python baselines/report.py",
                  defaults={"out": HERE / "report",
                            "pretrained": HERE.parent / "agents" / "pretrained"}))
