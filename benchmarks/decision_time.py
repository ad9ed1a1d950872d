"""Decision time of one robot's control step: analytical laws, SB3 (torch), ONNX.

    .venv/bin/python benchmarks/decision_time.py [--agent agents/pretrained/ppo_s0] [--calls 5000]

Times ``predict`` on one observation, as a robot's control loop calls it at
every period, for the nonlinear law, the SB3 agent (torch, one thread) and
the same agent exported to ONNX (onnxruntime, one thread), in the same run.
Prints the median over repeated batches of calls and the torch / ONNX ratio.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import wmr_gym
from wmr_gym.controllers import NonlinearController
from wmr_gym.controllers.onnx_policy import OnnxPolicy
from wmr_gym.core.outputs import add_results_option, check_results_option, save_results_option
from wmr_gym.sb3 import load_agent
from wmr_gym.sb3.export import export_onnx


def per_call(policy, obs: np.ndarray, calls: int, repeats: int = 7) -> float:
    """Median time of one ``predict`` [s] over ``repeats`` batches of ``calls``."""
    policy.predict(obs)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            policy.predict(obs)
        times.append((time.perf_counter() - t0) / calls)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agent", type=Path, default=Path("agents/pretrained/ppo_s0"),
                        help="agent directory (default agents/pretrained/ppo_s0)")
    parser.add_argument("--calls", type=int, default=5000, help="calls per batch (default 5000)")
    add_results_option(parser, "decision_time")
    args = parser.parse_args()
    if args.calls < 1:
        parser.error("--calls: must be >= 1")
    check_results_option(parser, args)
    torch.set_num_threads(1)
    agent = load_agent(args.agent)
    env = gym.make(wmr_gym.ENV_ID, **agent.env_kwargs)
    obs, _ = env.reset(seed=0)
    with tempfile.TemporaryDirectory() as tmp:
        onnx_policy = OnnxPolicy(export_onnx(agent, Path(tmp) / "agent.onnx"))
        law_env = gym.make(wmr_gym.ENV_ID)
        law_obs, _ = law_env.reset(seed=0)
        law = NonlinearController.for_env(law_env)
        t_law = per_call(law, law_obs, args.calls)
        # an agent with a prior gets its law from the env (one decision includes it)
        t_torch = per_call(agent(env), obs, args.calls)
        t_onnx = per_call(onnx_policy(env), obs, args.calls)
    print(f"one decision (median of 7 x {args.calls} calls, one thread):")
    print(f"  nonlinear law          {t_law * 1e6:7.2f} us")
    print(f"  {agent.name} (SB3, torch)  {t_torch * 1e6:7.2f} us")
    print(f"  {agent.name} (ONNX)        {t_onnx * 1e6:7.2f} us")
    print(f"  torch / ONNX           {t_torch / t_onnx:7.1f}x")
    save_results_option(args, "decision_time", [
        {"policy": name, "us a decision (one thread)": t * 1e6}
        for name, t in (("nonlinear law", t_law), (f"{agent.name} (SB3, torch)", t_torch),
                        (f"{agent.name} (ONNX)", t_onnx))])


if __name__ == "__main__":
    main()
