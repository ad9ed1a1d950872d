"""The step kernel alone: nanoseconds per row of its serial loop and of numba's team.

    .venv/bin/python benchmarks/kernel_speed.py [--rows 4096] [--steps 600]

It calls the kernel of a vector env directly (no Python glue, no autoreset:
every row is reset every 150 steps, so streamed references keep emitting), with
uniformly random actions, and prints the 10th percentile and the median of
the per-call times over the steps, for the default config and for ideal
conditions on a circle. Run it twice, on the code before and after a change,
back to back on a quiet machine: the noise of a shared machine moves single
figures by tens of percent, the 10th percentile least.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import wmr_gym
from wmr_gym.core.outputs import add_results_option, check_results_option, save_results_option

CONFIGS = {"default config": {}, "ideal, circle": {"conditions": "ideal", "trajectory": "circle"}}


def kernel_ns(rows: int, steps: int, options: dict) -> dict[str, tuple[float, float]]:
    """``{"serial" | "team": (p10, median)}`` [ns per row] of one config."""
    env = gym.make_vec(wmr_gym.ENV_ID, num_envs=rows, **options)
    env.reset(seed=0)
    sim = env.unwrapped.sim
    kernel = sim._step_kernel
    acts = np.random.default_rng(0).uniform(-1, 1, (64, rows, 2))
    result = {}
    for name in ("serial", "team"):
        run = getattr(kernel, name)
        times = []
        for s in range(steps):
            if s % 150 == 0:
                sim.reset(sim.all_rows, env.unwrapped._bank)
            args = sim.kernel_arguments(acts[s % 64])
            t0 = time.perf_counter()
            run(sim.all_rows, *args)
            times.append(time.perf_counter() - t0)
        ns = np.asarray(times[10:]) / rows * 1e9  # the first calls load code
        result[name] = (float(np.percentile(ns, 10)), float(np.median(ns)))
    env.close()
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rows", type=int, default=4096)
    parser.add_argument("--steps", type=int, default=600)
    add_results_option(parser, "kernel_speed")
    args = parser.parse_args()
    if args.rows < 1 or args.steps < 20:
        parser.error("--rows must be >= 1 and --steps >= 20")
    check_results_option(parser, args)
    records = []
    for label, options in CONFIGS.items():
        res = kernel_ns(args.rows, args.steps, options)
        print(f"{label:15s} {args.rows} rows: " + ", ".join(
            f"{name} {p10:6.1f} ns/row (p10), {med:6.1f} (median)"
            for name, (p10, med) in res.items()))
        records += [{"what": f"kernel, {label}, {name}", "rows": args.rows,
                     "ns_per_row_p10": p10, "ns_per_row_median": med}
                    for name, (p10, med) in res.items()]
    save_results_option(args, "kernel_speed", records)


if __name__ == "__main__":
    main()
