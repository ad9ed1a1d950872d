"""Env throughput against Gymnasium's own envs, quiet and with one core busy.

    .venv/bin/python benchmarks/env_speed.py [--mode quiet|contended|both] [--rounds N]

The same as ``wmr-gym bench`` (see ``wmr_gym/evaluation/bench.py``).
"""

import sys

from wmr_gym.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]], prog="python benchmarks/env_speed.py"))
