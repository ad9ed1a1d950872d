"""Throughput of a gain-tuning sweep on Ray with 1 and 2 workers, measured in one run.

    .venv/bin/python benchmarks/sweep_speed.py [--trials 40] [--episodes 4]

Starts a local Ray instance with 2 CPUs and runs the same Optuna search (the
nonlinear law, harsh conditions) twice: with one trial at a time, then with
two. Prints trials per second of each (each worker's first trial, which
imports the package and loads the compiled kernels, left out) and their
ratio. Needs the ray extra.
"""

import argparse
import tempfile
import time
from pathlib import Path

from wmr_gym.core.outputs import add_results_option, check_results_option, save_results_option


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=40, help="trials per run (default 40)")
    parser.add_argument("--episodes", type=int, default=4,
                        help="episodes per selection scenario (default 4)")
    add_results_option(parser, "sweep_speed")
    args = parser.parse_args()
    if args.trials < 2 or args.episodes < 1:
        parser.error("--trials must be >= 2 and --episodes >= 1")
    check_results_option(parser, args)
    import ray

    from wmr_gym.sweeps.gains import tune_gains

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    rates = {}
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, 2):
            t0 = time.perf_counter()
            rows = tune_gains("nonlinear", "harsh", args.trials, Path(tmp) / f"w{workers}",
                              episodes=args.episodes, concurrent=workers)
            # each worker's first trial also imports wmr_gym and loads the kernels: left out
            rows = sorted(rows, key=lambda r: r["start"])[workers:]
            span = max(r["end"] for r in rows) - min(r["start"] for r in rows)
            rates[workers] = len(rows) / span
            print(f"{workers} worker(s): {len(rows)} trials in {span:.1f} s "
                  f"({time.perf_counter() - t0:.1f} s with Ray's and the workers' start-up), "
                  f"{rates[workers]:.2f} trials/s", flush=True)
    print(f"2 workers / 1 worker: {rates[2] / rates[1]:.2f}x")
    save_results_option(args, "sweep_speed", [
        {"workers": w, "trials/s": r, "versus 1 worker": r / rates[1]}
        for w, r in rates.items()])


if __name__ == "__main__":
    main()
