"""The training side of residual learning on a law (:mod:`wmr_gym.controllers.prior`).

:class:`PriorVecEnv` sits between the native vector env and ``VecNormalize``: it
keeps each row's last raw observation, and turns the agent's action into the
env's with the prior's law, ``clip(a_law(obs) + scale * a, -1, 1)``, exactly as
:class:`~wmr_gym.controllers.agent.Agent` does in evaluation.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from wmr_gym.controllers.prior import LawPrior, combine_actions

try:  # the rl extra
    from stable_baselines3.common.vec_env import VecEnvWrapper
except ImportError as exc:  # pragma: no cover
    raise ImportError("wmr_gym.sb3 needs the 'rl' extra") from exc

__all__ = ["PriorVecEnv"]


class PriorVecEnv(VecEnvWrapper):
    """An SB3 vector env whose actions correct a law's.

    Parameters
    ----------
    venv : SB3VecEnv
        The robots (raw observations; put ``VecNormalize`` outside this wrapper).
    prior : LawPrior
        The law and the residual's scale. With ``observe_preset`` the observations
        this wrapper returns (the network's) end with each group's preset features
        (:meth:`~wmr_gym.controllers.prior.BoundPrior.network_input`); the law sees
        the env's own.
    """

    def __init__(self, venv: Any, prior: LawPrior) -> None:
        space = venv.observation_space
        extra = prior.extra_features
        if extra:
            from gymnasium import spaces

            space = spaces.Box(-np.inf, np.inf, (space.shape[0] + extra,), np.float32)
        super().__init__(venv, observation_space=space)
        self.prior = prior
        self.bound = [(rows, prior.bind_env(g))
                      for g, rows in zip(venv.groups, venv._slices, strict=True)]
        self._row_bound = [bound for rows, bound in self.bound
                           for _ in range(*rows.indices(venv.num_envs))]
        self._obs: NDArray[np.float32] | None = None

    def _network_input(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        if not self.prior.extra_features:
            return obs
        out = np.empty((self.num_envs, self.observation_space.shape[0]), dtype=np.float32)
        for rows, bound in self.bound:
            out[rows] = bound.network_input(obs[rows])
        return out

    def reset(self) -> NDArray[np.float32]:
        self._obs = self.venv.reset()
        return self._network_input(self._obs)

    def law_actions(self) -> NDArray[np.float32]:
        """The law's normalized actions for the last observations, ``(n_envs, 2)``."""
        if self._obs is None:
            raise RuntimeError("PriorVecEnv: step before reset")
        out = np.empty((self.num_envs, 2), dtype=np.float32)
        for rows, bound in self.bound:
            out[rows] = bound.law.predict(self._obs[rows])[0]
        return out

    def step_async(self, actions: NDArray[Any]) -> None:
        self.venv.step_async(combine_actions(self.law_actions(), actions, self.prior.scale))

    def step_wait(self) -> Any:
        obs, rewards, dones, infos = self.venv.step_wait()
        self._obs = obs
        if self.prior.extra_features:  # the value of a cut episode's last state, too
            for row, info in enumerate(infos):
                if "terminal_observation" in info:
                    info["terminal_observation"] = self._row_bound[row].network_input(
                        info["terminal_observation"])
        return self._network_input(obs), rewards, dones, infos
