"""A lower bound on any policy's position RMSE under ideal conditions, on the standard suite.

    .venv/bin/python benchmarks/ideal_bound.py [--json FILE]

The distance between the robot and its reference point shrinks at most as fast
as both move: ``d|p_d - p|/dt >= -(|v_d| + |v|) >= -(max_t |v_d| + v_max)``. So
each episode's error is at least ``max(0, e_0 - s t)`` with ``s`` that closing
speed, and its RMSE at least that ramp's RMSE. The IQM is monotone in each
value, so the IQM of these bounds over the ideal preset's 16 x 16 episodes
(the report's seeds) bounds every policy's IQM there, MPC included. The script
prints it beside half the best law's IQM (the MPC issue's ideal target).
"""

from __future__ import annotations

import argparse

import numpy as np

from wmr_gym.core.outputs import add_results_option, check_results_option, save_results_option
from wmr_gym.envs.vector_env import UnicycleTrackingVectorEnv
from wmr_gym.evaluation.scenarios import standard_suite
from wmr_gym.evaluation.statistics import iqm

#: The best law's ideal IQM in the committed reference (kanayama_tuned) [m].
BEST_LAW_IDEAL_IQM = 0.082


def episode_bounds(scenario, seed: int = 0) -> np.ndarray:
    """The lower bound of each episode's position RMSE [m] (module docstring)."""
    env = UnicycleTrackingVectorEnv(scenario.episodes, **scenario.env_kwargs())
    _, info = env.reset(seed=seed)
    e0 = np.hypot(info["error"][:, 0], info["error"][:, 1])
    speeds = [np.abs(info["reference_velocity"][:, 0])]
    still = np.zeros((scenario.episodes, 2), dtype=np.float32)  # the reference ignores it
    for _ in range(env.sim.n_steps):
        _, _, term, trunc, info = env.step(still)
        speeds.append(np.abs(info["reference_velocity"][:, 0]))
        if (term | trunc).all():
            break
    closing = env.action_map.v_max + np.max(speeds, axis=0)
    t = env.dt * np.arange(env.sim.n_steps + 1)
    ramp = np.maximum(0.0, e0[None, :] - closing[None, :] * t[:, None])
    return np.sqrt(np.mean(ramp**2, axis=0))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_results_option(parser, "ideal_bound")
    args = parser.parse_args()
    check_results_option(parser, args)
    scenarios = [sc for sc in standard_suite() if sc.conditions == "ideal"]
    bounds = np.concatenate([episode_bounds(sc) for sc in scenarios])
    small = np.concatenate([episode_bounds(sc) for sc in scenarios
                            if sc.initial_error == "small"])
    record = {"episodes": int(bounds.size), "iqm lower bound m": float(iqm(bounds)),
              "iqm lower bound, small initial errors m": float(iqm(small)),
              "half the best law's iqm m": BEST_LAW_IDEAL_IQM / 2}
    print(f"ideal preset, {bounds.size} episodes: any policy's IQM >= "
          f"{record['iqm lower bound m']:.4f} m "
          f"(half the best law's: {BEST_LAW_IDEAL_IQM / 2:.4f} m); small initial errors "
          f"alone: >= {record['iqm lower bound, small initial errors m']:.4f} m")
    save_results_option(args, "ideal_bound", [record])


if __name__ == "__main__":
    main()
