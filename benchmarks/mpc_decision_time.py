"""Decision time of nonlinear MPC beside the laws and an agent, in closed loop, on one core.

    .venv/bin/python benchmarks/mpc_decision_time.py [--episodes 3] [--busy] [--json FILE]

One robot (one env row) tracks a figure-eight under realistic conditions from
a large initial error; every decision's ``predict`` is timed, and p50 and p99
are printed for each policy in the same run: the MPC's real-time iteration
(one and three Gauss-Newton steps), the actuator-aware variant, the full IPOPT
solve (with the ``mpc`` extra), the nonlinear and Kanayama laws, and the PPO
agent with torch and with ONNX. The process is pinned to core 0; ``--busy`` keeps
core 1 busy with another process meanwhile, as on a robot's computer.
"""

from __future__ import annotations

import argparse
import importlib.util
import multiprocessing
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from wmr_gym.controllers import KanayamaController, NonlinearController
from wmr_gym.controllers.mpc import NMPCTracker
from wmr_gym.core.outputs import add_results_option, check_results_option, save_results_option
from wmr_gym.envs.vector_env import UnicycleTrackingVectorEnv

SCENARIO = {"trajectory": "figure_eight", "conditions": "realistic", "initial_error": "large"}


def _spin() -> None:  # pragma: no cover - the busy process
    os.sched_setaffinity(0, {1})
    while True:
        pass


def closed_loop(make, env_kwargs, episodes: int, steps: int | None = None
                ) -> tuple[np.ndarray, float]:
    """Per-decision times [s] and the median position RMSE [m] over ``episodes``
    (each cut at ``steps`` decisions if given)."""
    times, rmse = [], []
    for seed in range(episodes):
        env = UnicycleTrackingVectorEnv(1, **SCENARIO, **env_kwargs)
        policy = make(env)
        obs, _ = env.reset(seed=seed)
        errors = []
        for _ in range(min(int(env.sim.n_steps), steps or int(env.sim.n_steps))):
            t0 = time.perf_counter()
            action = policy.predict(obs)[0]
            times.append(time.perf_counter() - t0)
            obs, _, term, trunc, info = env.step(action)
            errors.append(float(np.hypot(*info["error"][0, :2])))
            if term[0] or trunc[0]:
                break
        rmse.append(float(np.sqrt(np.mean(np.square(errors)))))
    return np.array(times[1:]), float(np.median(rmse))  # the first call compiles


def _policies(episodes: int, agent_dir: Path | None, tmp: Path):
    mpc_kwargs = NMPCTracker.policy_env_kwargs()
    yield "nmpc rti (1 step)", (lambda e: NMPCTracker.for_env(e)), mpc_kwargs, episodes
    yield "nmpc rti (3 steps)", (lambda e: NMPCTracker.for_env(e, iterations=3)), mpc_kwargs, \
        episodes
    yield "nmpc_aware rti", (lambda e: NMPCTracker.for_env(e, model="aware")), mpc_kwargs, \
        episodes
    if importlib.util.find_spec("casadi") is not None:
        yield "nmpc ipopt", (lambda e: NMPCTracker.for_env(e, solver="ipopt")), mpc_kwargs, \
            episodes
    yield "nonlinear law", NonlinearController.for_env, {}, episodes
    yield "kanayama law", KanayamaController.for_env, {}, episodes
    if agent_dir is not None and importlib.util.find_spec("stable_baselines3") is not None:
        import torch

        from wmr_gym.sb3 import load_agent

        torch.set_num_threads(1)
        agent = load_agent(agent_dir)
        yield f"{agent.name} (torch)", agent, agent.env_kwargs, episodes  # binds its law
        if importlib.util.find_spec("onnxruntime") is not None:
            from wmr_gym.controllers.onnx_policy import OnnxPolicy
            from wmr_gym.sb3.export import export_onnx

            onnx = OnnxPolicy(export_onnx(agent, tmp / "agent.onnx"))
            yield f"{agent.name} (ONNX)", onnx, agent.env_kwargs, episodes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=3, help="episodes per policy (3)")
    parser.add_argument("--agent", type=Path, default=Path("agents/pretrained/ppo_s0"),
                        help="agent directory (default agents/pretrained/ppo_s0)")
    parser.add_argument("--steps", type=int, default=None,
                        help="decisions per episode (default: the whole episode, 400)")
    parser.add_argument("--busy", action="store_true", help="keep core 1 busy meanwhile")
    add_results_option(parser, "mpc_decision_time")
    args = parser.parse_args()
    if args.episodes < 1 or (args.steps is not None and args.steps < 2):
        parser.error("--episodes: must be >= 1, --steps >= 2")
    check_results_option(parser, args)
    agent_dir = args.agent if (args.agent / "config.json").is_file() else None
    os.sched_setaffinity(0, {0})
    spinner = None
    if args.busy:
        spinner = multiprocessing.Process(target=_spin, daemon=True)
        spinner.start()
    records = []
    try:
        with tempfile.TemporaryDirectory() as tmp:
            print(f"one decision, closed loop ({SCENARIO}), core 0"
                  f"{', core 1 busy' if args.busy else ''}:")
            print(f"  {'policy':22s} {'p50 [us]':>9s} {'p99 [us]':>9s} {'RMSE [m]':>9s}")
            for name, make, env_kwargs, episodes in _policies(args.episodes, agent_dir,
                                                               Path(tmp)):
                times, rmse = closed_loop(make, env_kwargs, episodes, args.steps)
                p50, p99 = np.percentile(times, [50, 99]) * 1e6
                print(f"  {name:22s} {p50:9.1f} {p99:9.1f} {rmse:9.4f}")
                records.append({"policy": name, "p50 us": float(p50), "p99 us": float(p99),
                                "decisions": int(times.size), "median rmse m": rmse,
                                "core 1 busy": bool(args.busy)})
    finally:
        if spinner is not None:
            spinner.terminate()
    save_results_option(args, "mpc_decision_time", records)


if __name__ == "__main__":
    main()
