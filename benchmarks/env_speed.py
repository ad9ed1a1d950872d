"""Env throughput against Gymnasium's own envs, measured in the same run.

    .venv/bin/python benchmarks/env_speed.py

Prints steps/s of the single env (default config, through ``gym.make``)
against ``Pendulum-v1``, and env-steps/s of the native vector env at
``num_envs=4096`` against ``CartPoleVectorEnv`` of the same size, both with
uniformly random actions and autoreset included. Numba compilation is
warmed up first and not timed.

Shared machines are noisy, and the noise drifts over seconds: each
comparison is measured in ``--rounds`` rounds that alternate the two envs
(``--seconds`` each), and the ratio is reported per round, as the median and
the range over the rounds.

``--mode contended`` runs the same comparisons while a busy process (a Python
loop, started and stopped by this script) occupies one core, as a learner or
another job would in real use; ``--mode both`` (the default) runs the quiet
comparisons and then the contended ones in the same run.
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import subprocess
import sys
import time

import gymnasium as gym
import numpy as np
from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv

import wmr_gym


def single_rate(env: gym.Env, actions: np.ndarray, seconds: float) -> float:
    env.reset(seed=0)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        n += len(actions)
    return n / (time.perf_counter() - t0)


def vector_rate(env, actions: np.ndarray, seconds: float) -> float:
    env.reset(seed=0)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for a in actions:
            env.step(a)
        n += len(actions) * actions.shape[1]
    return n / (time.perf_counter() - t0)


def compare(ours, theirs, rounds: int) -> tuple[list[float], list[float]]:
    """Alternate the two measurements ``rounds`` times; returns both rates."""
    a, b = [], []
    for _ in range(rounds):
        a.append(ours())
        b.append(theirs())
    return a, b


def summary(label: str, rates: list[float], refs: list[float], target: float) -> str:
    ratios = sorted(r / q for r, q in zip(rates, refs, strict=True))
    return (f"{label}: {statistics.median(rates):12,.0f} /s (median), ratio median "
            f"{statistics.median(ratios):.2f}, range {ratios[0]:.2f}-{ratios[-1]:.2f} over "
            f"{len(ratios)} rounds (target >= {target})")


@contextlib.contextmanager
def busy_core(enabled: bool):
    """A process that keeps one core busy while the block runs (when ``enabled``)."""
    if not enabled:
        yield
        return
    proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.3)  # let it start
        yield
    finally:
        proc.kill()
        proc.wait()


def run(args: argparse.Namespace, contended: bool) -> None:
    rng = np.random.default_rng(0)
    n, sec = args.num_envs, args.seconds
    print(f"=== {'contended: one core busy with another process' if contended else 'quiet'} ===")
    with busy_core(contended):
        measure(args, rng, n, sec, contended)


def measure(args: argparse.Namespace, rng: np.random.Generator, n: int, sec: float,
            contended: bool) -> None:
    target = 0.5 if contended else 0.6

    ours = gym.make(wmr_gym.ENV_ID)
    pend = gym.make("Pendulum-v1")
    single_actions = rng.uniform(-1, 1, (512, 2)).astype(np.float32)
    pend_actions = rng.uniform(-2, 2, (512, 1)).astype(np.float32)
    single_rate(ours, single_actions, 0.5)  # warm-up (numba cache)
    r_ours, r_pend = compare(lambda: single_rate(ours, single_actions, sec),
                             lambda: single_rate(pend, pend_actions, sec), args.rounds)
    print(f"Pendulum-v1 (single env): {statistics.median(r_pend):12,.0f} steps/s (median)")
    print(summary("single env, default config      ", r_ours, r_pend, 1.0))

    cart = CartPoleVectorEnv(num_envs=n)
    cart_acts = rng.integers(0, 2, (64, n))
    print(f"CartPoleVectorEnv(num_envs={n}) is the reference of each vector comparison")
    for label, opts in (("default config", {}),
                        ("ideal, circle", {"conditions": "ideal", "trajectory": "circle"})):
        venv = gym.make_vec(wmr_gym.ENV_ID, num_envs=n, **opts)
        acts = rng.uniform(-1, 1, (64, n, 2)).astype(np.float32)
        vector_rate(venv, acts[:8], 1.0)  # warm-up
        rates, refs = compare(lambda venv=venv, acts=acts: vector_rate(venv, acts, sec),
                              lambda: vector_rate(cart, cart_acts, sec), args.rounds)
        print(f"  CartPoleVectorEnv: {statistics.median(refs):12,.0f} env-steps/s (median)")
        print(summary(f"vector env ({n}), {label:14s}", rates, refs,
                      target if label == "default config" else 0.5))
        venv.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=1.0,
                        help="time per measurement [s] (default 1)")
    parser.add_argument("--rounds", type=int, default=5,
                        help="alternations per comparison (default 5)")
    parser.add_argument("--num-envs", type=int, default=4096, help="rows (default 4096)")
    parser.add_argument("--mode", choices=["quiet", "contended", "both"], default="both",
                        help="quiet machine, one core busy, or both in one run (default)")
    args = parser.parse_args()
    if args.seconds <= 0 or args.rounds < 1 or args.num_envs < 1:
        parser.error("--seconds must be > 0, --rounds and --num-envs >= 1")
    for contended in {"quiet": [False], "contended": [True], "both": [False, True]}[args.mode]:
        run(args, contended)


if __name__ == "__main__":
    main()
