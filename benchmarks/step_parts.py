"""Where one step of the vector env goes: the kernel, the resets, the info dict, the check.

    .venv/bin/python benchmarks/step_parts.py [--mode quiet|contended|both] [--rows 4096]

Runs the native vector env (default config, uniformly random actions,
next-step autoreset) for ``--seconds`` and times its parts with
``time.perf_counter`` around each: the step kernel (``sim.step``), the reset
of the rows that ended (``sim.reset_where``, and inside it the compiled
autoreset, or the Python reset when many rows end at once), the info dict,
the action check and ``new_outputs``.
Prints microseconds per step and each part's share of the step, quiet and
with one core busy (a process this script starts, as ``wmr-gym bench`` does).
The wrappers add their own cost (about a microsecond each): read the shares,
and compare runs of the same script.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

import wmr_gym
import wmr_gym.envs.vector_env as vector_env
from wmr_gym.core.outputs import add_results_option, check_results_option, save_results_option
from wmr_gym.evaluation.bench import MODES, busy_core


def _timed(fn: Callable[..., Any], label: str, totals: dict[str, list[float]]
           ) -> Callable[..., Any]:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            totals[label].append(time.perf_counter() - t0)

    return wrapper


def step_parts(rows: int, seconds: float, contended: bool) -> list[dict]:
    """Print the parts of a step at ``rows`` rows, quiet or with one core busy; returns
    them as records (the results file's)."""
    env = gym.make_vec(wmr_gym.ENV_ID, num_envs=rows).unwrapped
    sim = env.sim
    totals: dict[str, list[float]] = defaultdict(list)
    parts = ((sim, "step", "kernel (sim.step)"),
             (sim, "reset_where", "reset of the rows that ended (sim.reset_where)"),
             (sim._step_kernel, "reset_where", "  the compiled autoreset"),
             (sim, "reset", "  the Python reset (many rows)"),
             (env, "_infos", "info dict"),
             (sim, "new_outputs", "new_outputs"))
    for obj, name, label in parts:  # instance attributes shadow the methods of this env only
        setattr(obj, name, _timed(getattr(obj, name), label, totals))
    check = vector_env.check_action
    vector_env.check_action = _timed(check, "action check", totals)
    labels = [label for _, _, label in parts] + ["action check"]
    try:
        acts = np.random.default_rng(0).uniform(-1, 1, (64, rows, 2)).astype(np.float32)
        env.reset(seed=0)
        for a in acts:  # warm-up: compiled code loaded, a few episodes under way
            env.step(a)
        with busy_core(contended):
            totals.clear()
            steps, t0 = 0, time.perf_counter()
            while time.perf_counter() - t0 < seconds:
                for a in acts:
                    env.step(a)
                steps += len(acts)
            total = time.perf_counter() - t0
    finally:
        vector_env.check_action = check
    per_step = total / steps * 1e6
    print(f"=== {'contended: one core busy' if contended else 'quiet'}: {rows} rows, "
          f"{steps} steps, {per_step:.1f} us a step ({rows / per_step:.2f} M env-steps/s) ===")
    mode = "contended" if contended else "quiet"
    records = [{"mode": mode, "part": "whole step", "us a step": per_step, "share": 1.0}]
    for label in labels:
        times = totals[label]
        us = sum(times) / steps * 1e6
        print(f"{label:42s} {us:8.1f} us a step  {100 * us / per_step:5.1f} %  "
              f"({len(times) / steps:.2f} calls a step)")
        records.append({"mode": mode, "part": label.strip(), "us a step": us,
                        "share": us / per_step})
    return records


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rows", type=int, default=4096)
    parser.add_argument("--seconds", type=float, default=5.0, help="time per mode [s]")
    parser.add_argument("--mode", choices=list(MODES), default="both")
    add_results_option(parser, "step_parts")
    args = parser.parse_args()
    if args.rows < 1 or args.seconds <= 0:
        parser.error("--rows must be >= 1 and --seconds > 0")
    check_results_option(parser, args)
    records = []
    for contended in MODES[args.mode]:
        records += step_parts(args.rows, args.seconds, contended)
    save_results_option(args, "step_parts", records)


if __name__ == "__main__":
    main()
