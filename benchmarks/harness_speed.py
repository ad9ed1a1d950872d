"""Vectorized harness vs a plain loop over single envs, same scenario, same run.

    .venv/bin/python benchmarks/harness_speed.py [--json FILE]
"""

from __future__ import annotations

import argparse
import time

from wmr_gym.core.outputs import add_results_option, check_results_option, save_results_option
from wmr_gym.evaluation import Scenario, baseline_factories, run_episodes, run_episodes_loop


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_results_option(parser, "harness_speed")
    args = parser.parse_args()
    check_results_option(parser, args)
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
    save_results_option(args, "harness_speed", [
        {"episodes": 64, "vectorized [s]": t_vec, "loop of single envs [s]": t_loop,
         "speed-up": t_loop / t_vec, "target": ">= 20"}])


if __name__ == "__main__":
    main()
