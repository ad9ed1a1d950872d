"""docs/robot_loop.md: the loop a robot runs builds the env's observation and
gives the env's commands, step by step."""

import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym
from wmr_gym.controllers import NonlinearController

ROOT = Path(__file__).resolve().parents[1]


def _page_namespace():
    text = (ROOT / "docs" / "robot_loop.md").read_text()
    (code,) = re.findall(r"```python\n(.*?)```", text, re.S)
    namespace: dict = {}
    exec(compile(code, "docs/robot_loop.md", "exec"), namespace)
    return namespace


def _reference_now_and_ahead(env, k, steps, stride):
    sim = env.unwrapped.sim
    dt = env.unwrapped.dt
    times = dt * np.array([k, *(k + j * stride for j in range(1, steps + 1))])
    table = sim.config.reference.sample(np.minimum(times, sim.n_steps * dt))
    return table[0], table[1:, :3]


def test_law_loop_gives_the_env_observation_and_command():
    page = _page_namespace()
    env = gym.make(wmr_gym.ENV_ID, trajectory="figure_eight", conditions="ideal")
    obs, info = env.reset(seed=0)
    env_law = NonlinearController.for_env(env, zeta=0.7, b=2.0)
    for _ in range(40):
        reference = np.concatenate([info["reference_pose"], info["reference_velocity"]])
        np.testing.assert_allclose(page["observation"](info["pose"], reference), obs, atol=1e-5)
        command = page["law_step"](info["pose"], reference)
        np.testing.assert_allclose(command, env_law.command(obs), atol=1e-5)
        obs, _, _, _, info = env.step(env.unwrapped.command_to_action(command))


def test_agent_loop_gives_the_exported_agents_actions(tmp_path):
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("onnxruntime")
    from wmr_gym.controllers.onnx_policy import OnnxPolicy
    from wmr_gym.sb3 import load_agent
    from wmr_gym.sb3.export import export_onnx

    page = _page_namespace()
    agent = load_agent(ROOT / "agents" / "pretrained" / "ppo_s0")
    path = export_onnx(agent, tmp_path / "ppo.onnx")
    policy = page["exported_agent"](path, "ideal")
    opts = {k: v for k, v in agent.env_kwargs.items()}
    env = gym.make(wmr_gym.ENV_ID, trajectory="figure_eight", conditions="ideal", **opts)
    in_env = OnnxPolicy(path)(env)  # as the harness builds it: its law from the env
    layout = env.unwrapped.layout
    steps, stride = opts["observation"]["preview_steps"], opts["observation"].get(
        "preview_stride", 5)
    obs, info = env.reset(seed=0)
    for k in range(40):
        reference, preview = _reference_now_and_ahead(env, k, steps, stride)
        np.testing.assert_allclose(reference[:3], info["reference_pose"], atol=1e-9)
        previous = obs[layout.previous_action]
        ours = page["observation"](info["pose"], reference, preview, previous)
        np.testing.assert_allclose(ours, obs, atol=1e-5)
        command, action = page["agent_step"](policy, info["pose"], reference, preview, previous)
        np.testing.assert_allclose(action, in_env.predict(obs)[0], atol=1e-5)
        np.testing.assert_allclose(command, env.unwrapped.action_to_command(action), atol=1e-6)
        obs, _, _, _, info = env.step(action)
