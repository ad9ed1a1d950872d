"""Env throughput against Gymnasium's own envs, measured in the same run.

    .venv/bin/python benchmarks/env_speed.py

Prints steps/s of the single env (default config, through ``gym.make``)
against ``Pendulum-v1``, and env-steps/s of the native vector env at
``num_envs=4096`` against ``CartPoleVectorEnv`` of the same size, both with
uniformly random actions and autoreset included. Numba compilation is
warmed up first and not timed.
"""

from __future__ import annotations

import argparse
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="time per measurement")
    parser.add_argument("--num-envs", type=int, default=4096)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    n = args.num_envs

    ours = gym.make(wmr_gym.ENV_ID)
    pend = gym.make("Pendulum-v1")
    single_actions = rng.uniform(-1, 1, (512, 2)).astype(np.float32)
    pend_actions = rng.uniform(-2, 2, (512, 1)).astype(np.float32)
    single_rate(ours, single_actions, 0.5)  # warm-up (numba cache)
    r_ours = single_rate(ours, single_actions, args.seconds)
    r_pend = single_rate(pend, pend_actions, args.seconds)
    print(f"single env  wmr_gym (default config): {r_ours:12,.0f} steps/s")
    print(f"single env  Pendulum-v1             : {r_pend:12,.0f} steps/s")
    print(f"ratio single/Pendulum = {r_ours / r_pend:.2f}  (target >= 1.0)")

    results = {}
    for label, opts in (("default config", {}),
                        ("ideal, circle", {"conditions": "ideal", "trajectory": "circle"})):
        venv = gym.make_vec(wmr_gym.ENV_ID, num_envs=n, **opts)
        acts = rng.uniform(-1, 1, (64, n, 2)).astype(np.float32)
        vector_rate(venv, acts[:8], 1.0)  # warm-up
        results[label] = vector_rate(venv, acts, args.seconds)
    cart = CartPoleVectorEnv(num_envs=n)
    cart_acts = rng.integers(0, 2, (64, n))
    r_cart = vector_rate(cart, cart_acts, args.seconds)
    print(f"vector env  CartPoleVectorEnv(n={n}): {r_cart:12,.0f} env-steps/s")
    for label, rate in results.items():
        print(f"vector env  wmr_gym {label:14s} : {rate:12,.0f} env-steps/s  "
              f"ratio {rate / r_cart:.2f}  (target >= 0.5)")


if __name__ == "__main__":
    main()
