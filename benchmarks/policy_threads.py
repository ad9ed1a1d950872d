"""An SB3 agent's decision time on one and on two torch threads, quiet and with one core busy.

    .venv/bin/python benchmarks/policy_threads.py [--agent agents/pretrained/ppo_s0] [--batch 50]

Times ``Agent.predict`` (the harness's call: normalization and the policy's
forward pass) on ``--batch`` observations, the size of a scenario's batch
in the suites, with ``torch.set_num_threads(1)`` and ``(2)``, alternating
them in ``--rounds`` rounds of ``--seconds``, on a quiet machine and while a
busy process (started by this script) occupies one core. Prints the median
microseconds per call and the ratio two threads / one thread: why
``wmr-gym report`` and ``wmr-gym evaluate`` default to ``--threads 1``.
Needs the ``rl`` extra.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from wmr_gym.core.outputs import add_results_option, check_results_option, save_results_option
from wmr_gym.evaluation.bench import busy_core
from wmr_gym.sb3 import load_agent


def predict_us(agent, obs: np.ndarray, threads: int, seconds: float) -> float:
    """Mean microseconds per ``agent.predict(obs)`` on ``threads`` torch threads."""
    torch.set_num_threads(threads)
    agent.predict(obs)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        agent.predict(obs)
        n += 1
    return (time.perf_counter() - t0) / n * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--agent", type=Path, default=Path("agents/pretrained/ppo_s0"))
    parser.add_argument("--batch", type=int, default=50, help="observations per call")
    parser.add_argument("--seconds", type=float, default=1.0, help="time per measurement")
    parser.add_argument("--rounds", type=int, default=3)
    add_results_option(parser, "policy_threads")
    args = parser.parse_args()
    if args.batch < 1 or args.seconds <= 0 or args.rounds < 1:
        parser.error("--batch and --rounds must be >= 1, --seconds > 0")
    check_results_option(parser, args)
    records = []
    agent = load_agent(args.agent)
    env = gym.make(agent.env_id, **agent.env_kwargs)
    agent = agent(env)  # an agent with a prior gets its law
    size = env.observation_space.shape[0]
    obs = np.random.default_rng(0).normal(size=(args.batch, size)).astype(np.float32)
    before = torch.get_num_threads()
    try:
        for contended in (False, True):
            times: dict[int, list[float]] = {1: [], 2: []}
            with busy_core(contended):
                for _ in range(args.rounds):
                    for threads in times:
                        times[threads].append(predict_us(agent, obs, threads, args.seconds))
            one, two = (statistics.median(times[t]) for t in (1, 2))
            print(f"{'contended' if contended else 'quiet':9s} {args.agent.name}, "
                  f"{args.batch} observations: 1 thread {one:8.1f} us, 2 threads "
                  f"{two:8.1f} us a call (median of {args.rounds}); 2 / 1 = {two / one:.2f}")
            records.append({"mode": "contended" if contended else "quiet",
                            "agent": args.agent.name, "batch": args.batch,
                            "us a call, 1 thread": one, "us a call, 2 threads": two,
                            "2 / 1": two / one})
    finally:
        torch.set_num_threads(before)
    save_results_option(args, "policy_threads", records)


if __name__ == "__main__":
    main()
