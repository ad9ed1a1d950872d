"""Load long CSV references: time and peak memory of the O(n) spline.

Writes CSV logs of ``t, x, y`` at 20 Hz (a random smooth drive) into a
temporary folder, then times ``SplineReference.from_csv`` and building the env
on it, with the peak of Python-tracked memory (``tracemalloc``, numpy's
buffers included). As the reference measured in the same run, the dense
``n x n`` solve that the spline used before is timed at the sizes it can
afford, against the banded solve on the same knots.

Run: ``python benchmarks/csv_reference.py [--rows 6000 20000 72000]``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
import tracemalloc

import gymnasium as gym
import numpy as np

import wmr_gym  # noqa: F401 (registers the env)
from wmr_gym.core.outputs import add_results_option, check_results_option, save_results_option
from wmr_gym.references.splines import (
    SplineReference,
    _natural_second_derivatives,
    dense_second_derivatives,
)


def write_log(path: str, rows: int, rate: float = 20.0) -> None:
    """A smooth random drive of ``rows`` samples at ``rate`` Hz, as ``t, x, y``."""
    rng = np.random.default_rng(rows)
    t = np.arange(rows) / rate
    heading = np.cumsum(rng.normal(0.0, 0.02, rows))
    speed = 0.3 + 0.1 * np.sin(2 * np.pi * t / 60.0)
    x = np.cumsum(speed * np.cos(heading)) / rate
    y = np.cumsum(speed * np.sin(heading)) / rate
    np.savetxt(path, np.column_stack([t, x, y]), delimiter=",", header="t,x,y", comments="")


def measure(fn):
    tracemalloc.start()
    t0 = time.perf_counter()
    out = fn()
    wall = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return out, wall, peak


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, nargs="+", default=[6000, 20000, 72000],
                        help="CSV sizes to load (rows at 20 Hz); default: 6000 20000 72000")
    add_results_option(parser, "csv_reference")
    args = parser.parse_args()
    if any(r < 2 for r in args.rows):
        parser.error("--rows: every size must be >= 2")
    check_results_option(parser, args)
    records = []
    _natural_second_derivatives(np.arange(3.0), np.zeros((3, 2)))  # compile outside timing
    with tempfile.TemporaryDirectory() as tmp:
        print(f"{'rows':>7} {'from_csv [s]':>13} {'peak [MB]':>10} {'gym.make [s]':>13} "
              f"{'peak [MB]':>10}")
        for rows in args.rows:
            path = os.path.join(tmp, f"log_{rows}.csv")
            write_log(path, rows)
            ref, wall, peak = measure(lambda p=path: SplineReference.from_csv(p))
            env, wall_env, peak_env = measure(lambda p=path: gym.make(
                "wmr_gym/UnicycleTracking-v0", trajectory=p, warn_infeasible=False))
            env.reset(seed=0)
            env.close()
            print(f"{rows:7d} {wall:13.3f} {peak / 1e6:10.1f} {wall_env:13.3f} "
                  f"{peak_env / 1e6:10.1f}")
            records.append({"what": "load a CSV log", "rows": rows, "from_csv [s]": wall,
                            "from_csv peak [MB]": peak / 1e6, "gym.make [s]": wall_env,
                            "gym.make peak [MB]": peak_env / 1e6})
        print("\nsolve only, dense (former) vs tridiagonal, same knots:")
        print(f"{'rows':>7} {'dense [s]':>10} {'banded [s]':>11} {'ratio':>7} {'max |diff|':>11}")
        for rows in (500, 2000, 4000):
            rng = np.random.default_rng(0)
            t = np.cumsum(rng.uniform(0.02, 0.08, rows))
            y = rng.normal(size=(rows, 2))
            dense, wd, _ = measure(lambda t=t, y=y: dense_second_derivatives(t, y))
            band, wb, _ = measure(lambda t=t, y=y: _natural_second_derivatives(t, y))
            print(f"{rows:7d} {wd:10.4f} {wb:11.5f} {wd / wb:7.0f} "
                  f"{np.max(np.abs(dense - band)):11.2e}")
            records.append({"what": "spline solve, dense (former) vs tridiagonal",
                            "rows": rows, "dense [s]": wd, "tridiagonal [s]": wb,
                            "ratio": wd / wb, "max abs difference": float(
                                np.max(np.abs(dense - band)))})
    save_results_option(args, "csv_reference", records)


if __name__ == "__main__":
    main()
