"""Tracking of the MPC's real-time iteration against the full IPOPT solve, on the standard suite.

    .venv/bin/python benchmarks/mpc_solver_gap.py [--episodes 16] [--json FILE]

Both run the nominal model with the default weights on every scenario of the
standard suite (the same seeds); the script prints, per preset, the IQM of the
position RMSE of each solver and their ratio (the issue's target: the real-time
path within 5 % of the full solve). IPOPT needs the ``mpc`` extra and takes about
11 ms a decision: the whole suite (48 scenarios x 16 episodes x 400 decisions)
runs for about an hour on one core.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

import numpy as np

from wmr_gym.controllers.mpc import NMPCTracker
from wmr_gym.core.outputs import add_results_option, check_results_option, save_results_option
from wmr_gym.evaluation.harness import run_suite
from wmr_gym.evaluation.scenarios import standard_suite
from wmr_gym.evaluation.statistics import iqm


def _factory(solver: str):
    def factory(env, scenario):
        return NMPCTracker.for_env(env, solver=solver)

    factory.env_kwargs = NMPCTracker.policy_env_kwargs()
    return factory


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=16, help="episodes per scenario (16)")
    add_results_option(parser, "mpc_solver_gap")
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error("--episodes: must be >= 1")
    check_results_option(parser, args)
    import dataclasses

    scenarios = [dataclasses.replace(sc, episodes=args.episodes) for sc in standard_suite()]
    t0 = time.perf_counter()
    rows, _ = run_suite({"rti": _factory("rti"), "ipopt": _factory("ipopt")}, scenarios,
                        suite="standard")
    wall = time.perf_counter() - t0
    rmse: dict[tuple[str, str], list[float]] = defaultdict(list)
    for row in rows:
        rmse[(row["policy"], row["conditions"])].append(row["position_rmse"])
    print(f"standard suite, {args.episodes} episodes a scenario, {wall:.0f} s:")
    print(f"  {'preset':10s} {'rti IQM [m]':>12s} {'ipopt IQM [m]':>14s} {'rti / ipopt':>12s}")
    records = []
    for preset in ("ideal", "realistic", "harsh"):
        fast, full = iqm(rmse[("rti", preset)]), iqm(rmse[("ipopt", preset)])
        print(f"  {preset:10s} {fast:12.4f} {full:14.4f} {fast / full:12.3f}")
        records.append({"preset": preset, "rti iqm m": float(fast), "ipopt iqm m": float(full),
                        "ratio": float(fast / full), "episodes": len(rmse[("rti", preset)]),
                        "max abs episode gap m": float(np.max(np.abs(
                            np.subtract(rmse[("rti", preset)], rmse[("ipopt", preset)]))))})
    save_results_option(args, "mpc_solver_gap", records)


if __name__ == "__main__":
    main()
