"""SB3 VecEnv adapter against SB3's DummyVecEnv of single envs, measured in the same run.

    .venv/bin/python benchmarks/sb3_vec_env_speed.py [--num-envs 16 64 256]

Prints env-steps/s of :class:`wmr_gym.sb3.SB3VecEnv` (the native vector env
behind SB3's API) and of ``DummyVecEnv([gym.make(...)] * n)`` with the same
default config and uniformly random actions (autoreset included), and their
ratio. Numba compilation is warmed up first and not timed.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv

import wmr_gym
from wmr_gym.core.outputs import add_results_option, check_results_option, save_results_option
from wmr_gym.sb3 import make_sb3_vec_env


def rate(env, actions: np.ndarray, seconds: float) -> float:
    env.seed(0)
    env.reset()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for a in actions:
            env.step(a)
        n += actions.shape[0] * actions.shape[1]
    return n / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--num-envs", type=int, nargs="+", default=[16, 64, 256])
    parser.add_argument("--seconds", type=float, default=3.0, help="time per measurement")
    add_results_option(parser, "sb3_vec_env_speed")
    args = parser.parse_args()
    check_results_option(parser, args)
    rng = np.random.default_rng(0)
    records = []
    for n in args.num_envs:
        acts = rng.uniform(-1, 1, (32, n, 2)).astype(np.float32)
        ours = make_sb3_vec_env(n)
        dummy = DummyVecEnv([lambda: gym.make(wmr_gym.ENV_ID) for _ in range(n)])
        rate(ours, acts[:4], 0.5)  # warm-up
        rate(dummy, acts[:4], 0.5)
        r_ours = rate(ours, acts, args.seconds)
        r_dummy = rate(dummy, acts, args.seconds)
        print(f"n={n:5d}  SB3VecEnv {r_ours:12,.0f} env-steps/s   DummyVecEnv {r_dummy:10,.0f}"
              f" env-steps/s   ratio {r_ours / r_dummy:6.1f}x")
        records.append({"robots": n, "SB3VecEnv env-steps/s": r_ours,
                        "DummyVecEnv env-steps/s": r_dummy, "ratio": r_ours / r_dummy})
    save_results_option(args, "sb3_vec_env_speed", records)


if __name__ == "__main__":
    main()
