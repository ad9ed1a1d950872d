"""Hyperparameter files in rl-zoo3's YAML format.

A file maps an env id to the settings of one algorithm::

    wmr_gym/UnicycleTracking-v0:
      n_envs: 64
      n_timesteps: !!float 2e6
      policy: MlpPolicy
      normalize: "{'norm_obs': True, 'norm_reward': False}"
      learning_rate: lin_3e-4
      policy_kwargs: "dict(net_arch=[64, 64])"
      env_kwargs: {trajectory: random, conditions: realistic, action_mode: residual}

The same file is accepted by ``python -m rl_zoo3.train -conf FILE``; this
module applies rl-zoo3's conventions (``lin_`` schedules, ``policy_kwargs``
and ``normalize`` given as Python expressions, ``noise_type``/``noise_std``,
``train_freq`` lists) for ``agents/train.py``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from wmr_gym.controllers.prior import LawPrior
from wmr_gym.sb3.pretrain import Pretraining

__all__ = ["TrainingSpec", "linear_schedule", "override_entry", "parse_hyperparams",
           "read_hyperparams"]

#: Keys handled by the training script rather than the algorithm's constructor.
_SCRIPT_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "env_kwargs", "noise_type",
                "noise_std", "prior", "zero_action_init", "pretrain")
#: Keys of rl-zoo3 that this script does not implement.
_UNSUPPORTED = ("env_wrapper", "vec_env_wrapper", "frame_stack", "callback", "monitor_kwargs")


@dataclasses.dataclass(frozen=True)
class TrainingSpec:
    """One algorithm's settings, ready for SB3.

    Attributes
    ----------
    n_envs : int
        Robots stepped together.
    n_timesteps : int
        Total env steps.
    policy : str
        SB3 policy name.
    normalize : dict or None
        ``VecNormalize`` keyword arguments (``None``: no normalization).
    env_kwargs : dict
        The env's arguments.
    algo_kwargs : dict
        Everything else, for the algorithm's constructor (schedules and
        ``policy_kwargs`` already converted).
    noise : tuple of (str, float) or None
        Action noise type (``"normal"`` or ``"ornstein-uhlenbeck"``) and std.
    prior : LawPrior or None
        The law the agent's action corrects (``prior: {law: kanayama, gains:
        realistic, scale: 0.3}``, :mod:`wmr_gym.controllers.prior`); not rl-zoo3's.
    zero_action_init : bool
        Start the new policy's mean action at 0 (``zero_action_init: true``,
        :mod:`wmr_gym.sb3.action_head`): with a prior the untrained agent is its law;
        not rl-zoo3's.
    pretrain : Pretraining or None
        Behaviour cloning of an expert before RL (``pretrain: {expert: nmpc_aware}``,
        :mod:`wmr_gym.sb3.pretrain`; PPO, tracking, new runs); not rl-zoo3's.
    raw : dict
        The file's entry as written (saved next to the model).
    """

    n_envs: int
    n_timesteps: int
    policy: str
    normalize: dict[str, Any] | None
    env_kwargs: dict[str, Any]
    algo_kwargs: dict[str, Any]
    noise: tuple[str, float] | None
    raw: dict[str, Any]
    prior: LawPrior | None = None
    zero_action_init: bool = False
    pretrain: Pretraining | None = None


def linear_schedule(initial: float) -> Callable[[float], float]:
    """rl-zoo3's ``lin_<value>``: decays linearly from ``initial`` to 0 over training."""

    def schedule(progress_remaining: float) -> float:
        return progress_remaining * initial

    return schedule


def _expression(text: str, field: str) -> Any:
    import torch

    try:
        return eval(text, {"__builtins__": {}}, {"dict": dict, "nn": torch.nn, "True": True,
                                                  "False": False, "None": None})
    except Exception as exc:  # noqa: BLE001 - reported with the field's name
        raise ValueError(f"{field}: cannot evaluate {text!r}: {exc}") from exc


def parse_hyperparams(entry: Mapping[str, Any]) -> TrainingSpec:
    """Convert one env entry of a hyperparameter file.

    Raises
    ------
    ValueError
        On a key this script does not implement or a malformed value.
    """
    raw = dict(entry)
    unsupported = sorted(set(raw) & set(_UNSUPPORTED))
    if unsupported:
        raise ValueError(f"hyperparameters: {unsupported} are not supported by agents/train.py")
    if "n_timesteps" not in raw:
        raise ValueError("hyperparameters: n_timesteps is required")
    kwargs = {k: v for k, v in raw.items() if k not in _SCRIPT_KEYS}
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        value = kwargs.get(key)
        if isinstance(value, str):
            if not value.startswith("lin_"):
                raise ValueError(f"{key}: schedules must look like 'lin_3e-4', got {value!r}")
            kwargs[key] = linear_schedule(float(value[4:]))
    if isinstance(kwargs.get("policy_kwargs"), str):
        kwargs["policy_kwargs"] = _expression(kwargs["policy_kwargs"], "policy_kwargs")
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    normalize = raw.get("normalize", False)
    if isinstance(normalize, str):
        normalize = _expression(normalize, "normalize")
    if normalize is True:
        normalize = {}
    if normalize is not False and not isinstance(normalize, dict):
        raise ValueError(f"normalize: must be a bool, a dict or a dict expression, "
                         f"got {normalize!r}")
    noise = None
    if raw.get("noise_type") is not None:
        if raw["noise_type"] not in ("normal", "ornstein-uhlenbeck"):
            raise ValueError(f"noise_type: must be 'normal' or 'ornstein-uhlenbeck', got "
                             f"{raw['noise_type']!r}")
        noise = (raw["noise_type"], float(raw.get("noise_std", 0.1)))
    n_envs = raw.get("n_envs", 1)
    if not (isinstance(n_envs, int) and n_envs >= 1):
        raise ValueError(f"n_envs: must be an integer >= 1, got {n_envs!r}")
    zero_action_init = raw.get("zero_action_init", False)
    if not isinstance(zero_action_init, bool):
        raise ValueError(f"zero_action_init: must be true or false, got {zero_action_init!r}")
    return TrainingSpec(n_envs=n_envs, n_timesteps=int(float(raw["n_timesteps"])),
                        policy=str(raw.get("policy", "MlpPolicy")),
                        normalize=None if normalize is False else dict(normalize),
                        env_kwargs=dict(raw.get("env_kwargs") or {}), algo_kwargs=kwargs,
                        noise=noise, raw=raw, prior=LawPrior.from_value(raw.get("prior")),
                        zero_action_init=zero_action_init,
                        pretrain=Pretraining.from_value(raw.get("pretrain")))


def override_entry(entry: Mapping[str, Any], hyperparams: Mapping[str, Any] | None = None, *,
                   action_mode: str | None = None, conditions: Any = None,
                   n_timesteps: int | None = None, n_envs: int | None = None) -> TrainingSpec:
    """Apply a run's overrides to a file's entry (``spec.raw``) and parse the result.

    Parameters
    ----------
    entry : mapping
        One env entry of a hyperparameter file, as written.
    hyperparams : mapping, optional
        Entries that replace the file's (``{"learning_rate": 1e-4}``).
    action_mode, conditions : optional
        The env's ``action_mode`` and ``conditions`` (a preset or a list of presets:
        a training mixture; a list of one is the preset itself).
    n_timesteps, n_envs : int, optional
        The budget [env steps] and the robots stepped together.

    Raises
    ------
    ValueError
        As :func:`parse_hyperparams`.
    """
    raw = {**dict(entry), **dict(hyperparams or {})}
    env_kwargs = dict(raw.get("env_kwargs") or {})
    if action_mode is not None:
        env_kwargs["action_mode"] = action_mode
    if conditions is not None:
        if isinstance(conditions, (list, tuple)):
            conditions = conditions[0] if len(conditions) == 1 else list(conditions)
        env_kwargs["conditions"] = conditions
    raw["env_kwargs"] = env_kwargs
    if n_timesteps is not None:
        raw["n_timesteps"] = n_timesteps
    if n_envs is not None:
        raw["n_envs"] = n_envs
    return parse_hyperparams(raw)


def read_hyperparams(path: str | Path, env_id: str) -> TrainingSpec:
    """Read the entry of ``env_id`` from a YAML file in rl-zoo3's format.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If it has no entry for ``env_id`` or the entry is malformed.
    """
    import yaml

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such hyperparameter file")
    data = yaml.safe_load(path.read_text()) or {}
    if env_id not in data:
        raise ValueError(f"{path}: no entry for {env_id!r} (keys: {sorted(data)})")
    return parse_hyperparams(data[env_id])
