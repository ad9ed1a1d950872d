"""Stable-Baselines3 integration (needs the ``rl`` extra).

- :class:`SB3VecEnv` / :func:`make_sb3_vec_env`: the native vector env as an
  SB3 ``VecEnv`` (same-step autoreset, ``terminal_observation``,
  ``TimeLimit.truncated``), optionally a mixture of conditions.
- :class:`Agent`: a trained model with its observation normalization and
  env configuration, usable as a policy by the evaluation harness.

The names load their module on first use, so that importing a light
module (``wmr_gym.controllers.agent.ALGORITHMS`` for the command's options) does
not load SB3 and torch.
"""

from __future__ import annotations

import importlib
from typing import Any

#: The module that defines each public name (a saved agent is a policy, so it loads in
#: :mod:`wmr_gym.controllers.agent`, below the evaluation that runs it).
_HOMES = {"Agent": "wmr_gym.controllers.agent", "load_agent": "wmr_gym.controllers.agent",
          "SB3VecEnv": "wmr_gym.sb3.vec_env", "make_sb3_vec_env": "wmr_gym.sb3.vec_env"}

__all__ = sorted(_HOMES)


def __getattr__(name: str) -> Any:
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(home), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
