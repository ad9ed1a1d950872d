"""Evaluate trained agents with the benchmark harness, next to the analytical baselines.

    .venv/bin/python agents/evaluate.py agents/pretrained/ppo_s0 agents/pretrained/sac_s0 \
        [--model best_model] [--suites standard] [--out agents/report]

The same as ``wmr-gym evaluate`` with ``agents/report`` as the default
``--out``: every agent runs the same suites, seeds and metrics as the
baselines; the report has the same tables and figures, with the agents as
extra rows, and a table of each agent against the best baseline.
"""

import sys
from pathlib import Path

from wmr_gym.cli import main

HERE = Path(__file__).resolve().parent

if __name__ == "__main__":
    sys.exit(main(["evaluate", *sys.argv[1:]], prog="python agents/evaluate.py",
                  defaults={"out": HERE / "report"}))
