"""Stable-Baselines3 integration (needs the ``rl`` extra).

- :class:`SB3VecEnv` / :func:`make_sb3_vec_env`: the native vector env as an
  SB3 ``VecEnv`` (same-step autoreset, ``terminal_observation``,
  ``TimeLimit.truncated``), optionally a mixture of conditions.
- :class:`Agent`: a trained model with its observation normalization and
  env configuration, usable as a policy by the evaluation harness.
"""

from wmr_gym.sb3.agent import Agent, load_agent
from wmr_gym.sb3.vec_env import SB3VecEnv, make_sb3_vec_env

__all__ = ["Agent", "SB3VecEnv", "load_agent", "make_sb3_vec_env"]
