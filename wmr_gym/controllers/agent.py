"""Trained SB3 agents as policies of the evaluation harness.

An agent directory (written by ``agents/train.py``) holds:

- ``<name>.zip``: the SB3 model (``model`` final, ``best_model`` best on the
  held-out references);
- ``<name>_vecnormalize.pkl`` (``vecnormalize.pkl`` for the final model):
  the observation-normalization statistics of ``VecNormalize``;
- ``config.json``: algorithm, hyperparameters, env arguments, seed, steps,
  training time and the command that trained it.

:class:`Agent` applies the normalization to raw observations, so it takes
the env's observation like any controller of :mod:`wmr_gym.controllers`,
and it is its own harness factory: it carries the env options it was trained
with (observation layout, action mode) in :attr:`Agent.env_kwargs`.
"""

from __future__ import annotations

import json
import pickle
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from wmr_gym.controllers.base import POLICY_ENV_KEYS
from wmr_gym.controllers.prior import (
    BoundPrior,
    LawPrior,
    bind_policy,
    extra_features,
    require_bound,
)

__all__ = ["Agent", "ALGORITHMS", "companion_path", "load_agent", "inspect_model_zip",
           "check_model_zip", "load_statistics", "read_run_config"]


def _algorithms() -> dict[str, Any]:
    from stable_baselines3 import PPO, SAC, TD3

    return {"ppo": PPO, "sac": SAC, "td3": TD3}


#: Algorithm names accepted by :func:`load_agent` and ``agents/train.py``.
ALGORITHMS = ("ppo", "sac", "td3")


def inspect_model_zip(path: str | Path) -> tuple[str | None, tuple[int, ...]]:
    """The algorithm (``"ppo"``, ``"sac"``, ``"td3"`` or ``None``) and the
    observation shape of a Stable-Baselines3 model file, read without loading it.

    Raises
    ------
    ValueError
        One line naming the file and what is wrong: not a zip (empty, cut or
        foreign), a damaged zip, no ``data`` or ``policy.pth`` entry.
    """
    path = Path(path)
    if not zipfile.is_zipfile(path):
        size = path.stat().st_size
        raise ValueError(f"{path}: not a zip file ({'empty' if size == 0 else f'{size} bytes'}"
                         "; cut, or not a Stable-Baselines3 model)")
    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            if "data" not in names:
                raise ValueError(f"{path}: no 'data' entry; cut, damaged or not a "
                                 "Stable-Baselines3 model")
            if "policy.pth" not in names:
                raise ValueError(f"{path}: no 'policy.pth' entry (the network's weights); "
                                 "not a whole Stable-Baselines3 model")
            data = json.loads(archive.read("data"))
    except (zipfile.BadZipFile, OSError, EOFError, UnicodeDecodeError, json.JSONDecodeError
            ) as exc:
        raise ValueError(f"{path}: a damaged model zip ({type(exc).__name__}: {exc})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: its 'data' entry is not an SB3 model's")
    module = str((data.get("policy_class") or {}).get("__module__", ""))
    algo = ("sac" if ".sac." in module else "td3" if ".td3." in module
            else "ppo" if "rollout_buffer_class" in data else None)
    shape = (data.get("observation_space") or {}).get("_shape") or ()
    return algo, tuple(int(n) for n in shape)


def load_statistics(path: str | Path, shape: tuple[int, ...] = ()) -> Any:
    """The ``VecNormalize`` statistics pickled at ``path``, checked against a
    model that takes observations of ``shape`` (``()``: unknown, not checked).

    Raises
    ------
    ValueError
        Naming the file: not loadable, not statistics, or of another size.
    """
    path = Path(path)
    try:
        with path.open("rb") as fh:
            stats = pickle.load(fh)
    except Exception as exc:  # pickle raises many kinds for a damaged file
        raise ValueError(f"{path}: not loadable normalization statistics, the file may "
                         f"be truncated ({type(exc).__name__}: {exc})") from None
    if not hasattr(stats, "normalize_obs") or not hasattr(stats, "obs_rms"):
        raise ValueError(f"{path}: holds a {type(stats).__name__}, not VecNormalize statistics")
    size, n_obs = int(np.size(getattr(stats.obs_rms, "mean", ()))), int(np.prod(shape))
    if shape and size != n_obs:
        raise ValueError(f"{path}: statistics of observations of size {size}, but the model "
                         f"beside it takes {n_obs}; they come from different runs")
    return stats


def check_model_zip(path: str | Path, algo: str, origin: str) -> tuple[int, ...]:
    """Check that the model file ``path`` holds an ``algo`` model (``origin`` says
    where ``algo`` comes from); returns its observation shape."""
    found, shape = inspect_model_zip(path)
    if found != algo:
        raise ValueError(f"{path}: holds a {found or 'unknown'} model, not {algo} ({origin})")
    return shape


def read_run_config(cfg_file: Path) -> tuple[dict[str, Any], LawPrior | None]:
    """A training run's ``config.json`` and the prior it records (``None``: none).

    Raises
    ------
    ValueError
        Naming the file, if it is not readable JSON, not an object, or its ``prior``
        is not a valid :class:`~wmr_gym.controllers.prior.LawPrior`.
    """
    try:
        config = json.loads(cfg_file.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{cfg_file}: not a readable agent config ({exc})") from None
    if not isinstance(config, dict):
        raise ValueError(f"{cfg_file}: expected a JSON object, got {type(config).__name__}")
    try:
        return config, LawPrior.from_value(config.get("prior"))
    except ValueError as exc:
        raise ValueError(f"{cfg_file}: {exc}") from None


def companion_path(model_zip: str | Path, kind: str = "vecnormalize") -> Path:
    """The file saved beside a model: its ``"vecnormalize"`` statistics or ``"replay_buffer"``.

    ``model.zip`` -> ``vecnormalize.pkl``; ``best_model.zip`` ->
    ``best_model_vecnormalize.pkl``; SB3 checkpoints ``rl_model_N_steps.zip``
    -> ``rl_model_vecnormalize_N_steps.pkl`` (``CheckpointCallback``'s names).
    """
    model_zip = Path(model_zip)
    stem = model_zip.stem
    if stem == "model":
        return model_zip.with_name(f"{kind}.pkl")
    if stem.startswith("rl_model_"):
        return model_zip.with_name(stem.replace("rl_model_", f"rl_model_{kind}_", 1) + ".pkl")
    return model_zip.with_name(f"{stem}_{kind}.pkl")


class Agent:
    """An SB3 model with its observation normalization and env options.

    Parameters
    ----------
    model : stable_baselines3.common.base_class.BaseAlgorithm
        The trained model.
    vec_normalize : VecNormalize, optional
        Statistics applied to raw observations (``None``: none).
    env_kwargs : mapping, optional
        The env options of training; those in
        :data:`~wmr_gym.controllers.base.POLICY_ENV_KEYS` are used when the
        harness builds an env for this agent.
    name : str
        Label in reports.
    source : str
        Where it was loaded from (for reports).
    prior : LawPrior, optional
        The law whose action the network's corrects (residual learning on a law,
        :mod:`wmr_gym.controllers.prior`); ``None``: the network's action is applied.
    """

    def __init__(self, model: Any, vec_normalize: Any = None,
                 env_kwargs: Mapping[str, Any] | None = None, name: str = "agent",
                 source: str = "", prior: LawPrior | None = None) -> None:
        self.model = model
        self.prior = prior
        #: The prior built for the env of the last :meth:`__call__`.
        self.bound: BoundPrior | None = None
        self.source = source or name
        self.vec_normalize = vec_normalize
        self.name = name
        self.train_env_kwargs = dict(env_kwargs or {})
        self.env_kwargs = {k: v for k, v in self.train_env_kwargs.items() if k in POLICY_ENV_KEYS}
        self.tracked_point_offset = 0.0
        #: The task it was trained on (``config.json``'s ``env_id``).
        self.env_id = "wmr_gym/UnicycleTracking-v0"

    def normalize(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """Raw observation(s) ``(..., n_obs)`` to what the network was trained on."""
        if self.vec_normalize is None:
            return obs
        return np.asarray(self.vec_normalize.normalize_obs(obs), dtype=np.float32)

    def predict(self, observation: NDArray[np.float32], state: Any = None,
                episode_start: Any = None, deterministic: bool = True
                ) -> tuple[NDArray[np.float32], Any]:
        """SB3's ``predict`` on *raw* observations ``(2+?,)`` or ``(n, n_obs)``.

        Returns normalized actions in ``[-1, 1]^2`` and ``None``. With a prior, the
        action is the law's corrected by the network's (:func:`combine_actions`).
        """
        obs = np.asarray(observation, dtype=np.float32)
        net_obs = self._network_input(obs)
        policy = getattr(self.model, "policy", None)  # an SB3 model's (a test's fake has none)
        if deterministic and state is None and net_obs.ndim in (1, 2) and hasattr(policy,
                                                                                 "_predict"):
            # one observation is a batch of one row, as SB3's predict makes it
            action = self._deterministic_actions(policy, net_obs.reshape(-1, net_obs.shape[-1]))
            action = action.reshape(*net_obs.shape[:-1], action.shape[-1])
        else:
            action, state = self.model.predict(net_obs, state=state, episode_start=episode_start,
                                               deterministic=deterministic)
        return self._applied(obs, action), state

    @staticmethod
    def predict_together(agents: Sequence[Agent], observations: Sequence[NDArray[np.float32]]
                         ) -> list[NDArray[np.float32]] | None:
        """The deterministic actions of several copies of one agent, each bound to its
        own env (the harness binds the prior per env), for their batches of raw
        observations ``(n_i, n_obs)``: one network call on all the rows instead of one
        per copy. The actions are each copy's :meth:`predict`'s up to the last bits of
        torch's matrix products, which may depend on the number of rows.

        Returns ``None`` when the copies are not of one SB3 model and its statistics
        (the caller then asks each copy).
        """
        first = agents[0]
        policy = getattr(first.model, "policy", None)
        if not hasattr(policy, "_predict") or any(
                a.model is not first.model or a.vec_normalize is not first.vec_normalize
                for a in agents):
            return None
        obs = [np.asarray(o, dtype=np.float32) for o in observations]
        if any(o.ndim != 2 for o in obs):
            return None
        net_obs = np.concatenate([a._network_input(o) for a, o in zip(agents, obs, strict=True)])
        actions = np.split(first._deterministic_actions(policy, net_obs),
                           np.cumsum([len(o) for o in obs])[:-1])
        return [a._applied(o, act) for a, o, act in zip(agents, obs, actions, strict=True)]

    def _network_input(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """What the network decides on for raw observations ``obs``: with a prior, the
        observation its law adds to (:meth:`BoundPrior.network_input`), normalized."""
        if self.prior is None:
            return self.normalize(obs)
        bound = require_bound(self.bound, f"agent {self.name!r}")
        return self.normalize(bound.network_input(obs))

    def _applied(self, obs: NDArray[np.float32], action: Any) -> NDArray[np.float32]:
        """The network's ``action`` for raw observations ``obs``, clipped to ``[-1, 1]``
        and, with a prior, correcting its law's (:func:`combine_actions`)."""
        action = np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)
        if self.prior is None:
            return action
        return require_bound(self.bound, f"agent {self.name!r}").correct(obs, action)

    @staticmethod
    def _deterministic_actions(policy: Any, net_obs: NDArray[np.float32]) -> NDArray[Any]:
        """An SB3 ``policy``'s deterministic actions ``(n, n_act)`` for a batch ``(n, n_obs)``
        of network inputs: those of ``model.predict(net_obs, deterministic=True)``, bit for bit
        (``tests/test_agents.py`` checks it for every algorithm), without its per-call
        checks and its switch of every layer to evaluation mode (together about a fifth
        of :meth:`predict`'s time for a batch of 32 on one thread): the switch happens
        only when the policy is in training mode."""
        import torch

        if policy.training:
            policy.set_training_mode(False)
        with torch.no_grad():
            actions = policy._predict(torch.as_tensor(net_obs, device=policy.device),
                                      deterministic=True)
        actions = actions.cpu().numpy().reshape((-1, *policy.action_space.shape))
        if policy.squash_output:
            return policy.unscale_action(actions)
        return np.clip(actions, policy.action_space.low, policy.action_space.high)

    def __call__(self, env: Any, scenario: Any = None) -> Agent:
        """Harness factory: check the env matches and return ``self``."""
        space = getattr(env, "single_observation_space", env.observation_space)
        expected = tuple(self.model.observation_space.shape)
        extra = extra_features(self.prior)
        if (*space.shape[:-1], space.shape[-1] + extra) != expected:
            raise ValueError(f"observation: agent {self.name!r} was trained on observations of "
                             f"shape {expected}" + (f" ({extra} of them its prior's)" if extra
                                                    else "") + f", the env gives "
                             f"{space.shape}; build the env with the agent's env_kwargs "
                             f"{self.env_kwargs}")
        return bind_policy(self, lambda prior: prior.bind_env(env))


def load_agent(path: str | Path, model: str = "best_model", name: str | None = None) -> Agent:
    """Load an agent directory written by ``agents/train.py``.

    Parameters
    ----------
    path : str or Path
        The directory (holding ``config.json``).
    model : str
        ``"best_model"`` (best held-out score) or ``"model"`` (final), or
        a checkpoint such as ``"checkpoints/rl_model_2400000_steps"``.
    name : str, optional
        Label (default: the directory name).

    Raises
    ------
    FileNotFoundError
        If the directory, its ``config.json``, the model file or (for a model
        trained with ``VecNormalize``) its statistics are missing.
    ValueError
        If one of those files is damaged or truncated, the model is of
        another algorithm than the config's, or the statistics are of another
        observation size than the model's (the message names the file).
    """
    path = Path(path)
    cfg_file = path / "config.json"
    if not cfg_file.is_file():
        raise FileNotFoundError(f"{cfg_file}: no agent config (train with agents/train.py)")
    config, prior = read_run_config(cfg_file)
    algo = config.get("algo")
    if algo not in ALGORITHMS:
        raise ValueError(f"{cfg_file}: algo must be one of {ALGORITHMS}, got {algo!r}")
    zip_file = path / f"{model}.zip"
    if not zip_file.is_file():
        raise FileNotFoundError(f"{zip_file}: no such model in {path}")
    shape = check_model_zip(zip_file, algo, f"{cfg_file.name} says algo {algo!r}")
    stats = companion_path(zip_file)
    vec_normalize = None
    if stats.is_file():
        vec_normalize = load_statistics(stats, shape)
        vec_normalize.training = False
    elif config.get("hyperparams", {}).get("normalize", False) not in (False, None):
        raise FileNotFoundError(f"{stats}: the agent was trained with VecNormalize but its "
                                f"statistics are missing")
    try:
        sb3_model = _algorithms()[algo].load(zip_file, device="cpu")
    except Exception as exc:  # what the checks above cannot see fails deep inside SB3 and torch
        raise ValueError(f"{zip_file}: not a loadable {algo} model ({type(exc).__name__}: "
                         f"{exc})") from None
    agent = Agent(sb3_model, vec_normalize, config.get("env_kwargs", {}), name or path.name,
                  source=str(zip_file), prior=prior)
    agent.env_id = str(config.get("env_id", agent.env_id))
    return agent
