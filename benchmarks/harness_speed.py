"""Vectorized harness vs a plain loop over single envs, same scenario, same run.

    .venv/bin/python benchmarks/harness_speed.py [--json FILE]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from wmr_gym.core.outputs import check_benchmark_file, write_benchmark_results
from wmr_gym.evaluation import Scenario, baseline_factories, run_episodes, run_episodes_loop


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--json", type=Path, metavar="FILE", help="also write the results "
                        "to FILE (e.g. benchmarks/results/harness_speed.json)")
    args = parser.parse_args()
    try:
        if args.json is not None:
            check_benchmark_file(args.json)
    except ValueError as exc:
        parser.error(str(exc))
    fac = baseline_factories(["nonlinear"])["nonlinear"]
    sc = Scenario("bench", "figure_eight", "realistic", "large", episodes=64)
    run_episodes(fac, Scenario("warm", episodes=2, duration=1.0))  # compile / cache
    run_episodes_loop(fac, Scenario("warm", episodes=1, duration=1.0))
    t0 = time.perf_counter()
    run_episodes(fac, sc)
    t_vec = time.perf_counter() - t0
    t0 = time.perf_counter()
    run_episodes_loop(fac, sc)
    t_loop = time.perf_counter() - t0
    print(f"64 episodes x 400 steps: vectorized {t_vec:.2f} s, loop {t_loop:.2f} s, "
          f"speed-up {t_loop / t_vec:.1f}x (target >= 20x)")
    if args.json is not None:
        record = {"episodes": 64, "vectorized [s]": t_vec, "loop of single envs [s]": t_loop,
                  "speed-up": t_loop / t_vec, "target": ">= 20"}
        command = " ".join(["python benchmarks/harness_speed.py", *sys.argv[1:]])
        write_benchmark_results(args.json, "harness_speed", command, [record])
        print(f"results written to {args.json}")


if __name__ == "__main__":
    main()
