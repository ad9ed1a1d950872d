"""Behaviour cloning of an expert before reinforcement learning (``pretrain``).

A hyperparameter file's ``pretrain: {expert: nmpc_aware}`` makes a new PPO run
start from a network that imitates the expert: the expert (a tracking baseline,
nonlinear MPC included, with the tuned gains of each robot's preset) drives
``robots`` robots per training preset for ``steps`` control periods, on the
run's own env options, and the policy's mean action is fitted to what it did
(least squares). With a prior (:mod:`wmr_gym.sb3.prior`) the network learns the
correction that turns the law's action into the expert's,
``clip((a_expert - a_law) / scale, -1, 1)``. The expert sees the observation it
needs (MPC: a preview of its horizon at stride 1), the network the run's: a second
env with the run's observation steps in lockstep, same seed and same actions, so
the two observe the same robots (checked at every step). The run's
``VecNormalize`` statistics start as the data's.

Training counts the time this takes as training time: the time budget and the
times to beat include it.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from wmr_gym.controllers import BASELINES
from wmr_gym.controllers.gains import GAIN_SPACES
from wmr_gym.controllers.prior import LawPrior
from wmr_gym.core.validation import check_integer, check_positive, from_mapping, require
from wmr_gym.robot.conditions import gains_preset, mixture

__all__ = ["Pretraining", "check_pretraining", "expert_data", "clone_expert", "pretrain"]

#: Bounds with a sane use.
MAX_ROBOTS, MAX_STEPS, MAX_EPOCHS = 4096, 100_000, 10_000


@dataclasses.dataclass(frozen=True)
class Pretraining:
    """What ``pretrain`` clones, and how.

    Attributes
    ----------
    expert : str
        A tracking baseline of :data:`~wmr_gym.controllers.BASELINES`
        (``"nmpc_aware"``: nonlinear MPC that predicts each preset's delay and velocity
        loop; ``"nmpc"``; a law).
    tuned : bool
        The expert has the committed tuned gains of each robot's preset (else its
        default gains).
    robots : int
        Robots per training preset.
    steps : int
        Control periods each robot is driven for (episodes restart as in training).
    epochs : int
        Passes over the data.
    batch_size : int
        Samples per gradient step.
    learning_rate : float
        Adam's initial step size, decayed linearly to 0 over the epochs.
    """

    expert: str
    tuned: bool = True
    robots: int = 32
    steps: int = 1500
    epochs: int = 40
    batch_size: int = 512
    learning_rate: float = 1e-3

    def __post_init__(self) -> None:
        require(self.expert in BASELINES, "Pretraining", "expert",
                f"must be one of {sorted(BASELINES)}, got {self.expert!r}")
        require(isinstance(self.tuned, bool), "Pretraining", "tuned",
                f"must be true or false, got {self.tuned!r}")
        require(not self.tuned or self.expert in GAIN_SPACES, "Pretraining", "tuned",
                f"{self.expert!r} has no tuned gains; give tuned: false")
        for field, high in (("robots", MAX_ROBOTS), ("steps", MAX_STEPS),
                            ("epochs", MAX_EPOCHS), ("batch_size", MAX_ROBOTS * MAX_STEPS)):
            check_integer("Pretraining", field, getattr(self, field), 1, high)
        check_positive("Pretraining", "learning_rate", self.learning_rate, high=1.0)

    @classmethod
    def from_value(cls, value: Any) -> Pretraining | None:
        """``None``, a :class:`Pretraining` or a mapping of its fields (unknown keys
        and bad values raise ``ValueError`` naming the field)."""
        if value is None or isinstance(value, Pretraining):
            return value
        if not isinstance(value, Mapping):
            raise ValueError(f"pretrain: expected a mapping with 'expert' and optionally "
                             f"{[f.name for f in dataclasses.fields(cls)][1:]}, got {value!r}")
        return from_mapping(cls, value)

    def as_dict(self) -> dict[str, Any]:
        """The fields, for ``config.json``."""
        return dataclasses.asdict(self)


def check_pretraining(pretraining: Pretraining | None, algo: str, env_id: str,
                      env_kwargs: Mapping[str, Any]) -> None:
    """Before any work: ``pretrain`` is for a new PPO run on the tracking task with
    absolute actions (the expert's actions are the env's)."""
    from wmr_gym import ENV_ID

    if pretraining is None:
        return
    require(algo == "ppo", "Pretraining", "expert",
            f"behaviour cloning is implemented for ppo, not {algo!r}")
    require(env_id == ENV_ID, "Pretraining", "expert",
            f"the experts are tracking baselines; the task {env_id!r} has none")
    mode = env_kwargs.get("action_mode", "absolute")
    require(mode == "absolute", "Pretraining", "expert",
            f"needs action_mode 'absolute' (the expert's actions are the env's), got {mode!r}")


def _lockstep_envs(pretraining: Pretraining, env_kwargs: Mapping[str, Any], conditions: Any
                   ) -> tuple[Any, Any, Any]:
    """The expert's env (its observation), the network's (the run's) and the expert."""
    from wmr_gym.envs.vector_env import UnicycleTrackingVectorEnv

    cls = BASELINES[pretraining.expert]
    expert_kwargs = {**env_kwargs, **cls.policy_env_kwargs()}
    make = [UnicycleTrackingVectorEnv(pretraining.robots, autoreset_mode="same_step",
                                      conditions=conditions, **kwargs)
            for kwargs in (expert_kwargs, env_kwargs)]
    gains = {"gains": "tuned", "conditions": gains_preset(conditions)} if pretraining.tuned \
        else {}
    return make[0], make[1], cls.for_env(make[0], **gains)


def _group_data(pretraining: Pretraining, env_kwargs: Mapping[str, Any], conditions: Any,
                prior: LawPrior | None, seed: int
                ) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """One preset's samples: the network's inputs and targets, ``(robots * steps, .)``."""
    expert_env, agent_env, expert = _lockstep_envs(pretraining, env_kwargs, conditions)
    bound = prior.bind_env(agent_env) if prior is not None else None
    obs_e, _ = expert_env.reset(seed=seed)
    obs_a, _ = agent_env.reset(seed=seed)
    inputs, targets = [], []
    shared = slice(0, agent_env.layout.feedforward.stop)  # e and the feedforward
    done_e = done_a = np.ones(pretraining.robots, dtype=np.bool_)  # every episode starts
    for _ in range(pretraining.steps):
        if not (np.array_equal(obs_e[:, shared], obs_a[:, shared])
                and np.array_equal(done_e, done_a)):
            raise RuntimeError("pretrain: the expert's env and the run's left lockstep")
        action, _ = expert.predict(obs_e, episode_start=done_e)
        if bound is None:
            inputs.append(np.array(obs_a, dtype=np.float32))
            targets.append(np.asarray(action, dtype=np.float32))
        else:
            law = bound.law.predict(obs_a)[0]
            inputs.append(bound.network_input(obs_a))
            targets.append(np.clip((action - law) / prior.scale, -1.0, 1.0))  # type: ignore[union-attr]
        obs_e, _, term_e, trunc_e, _ = expert_env.step(action)
        obs_a, _, term_a, trunc_a, _ = agent_env.step(action)
        done_e, done_a = term_e | trunc_e, term_a | trunc_a
    expert_env.close()
    agent_env.close()
    return (np.concatenate(inputs).astype(np.float32),
            np.concatenate(targets).astype(np.float32))


def expert_data(pretraining: Pretraining, env_kwargs: Mapping[str, Any], conditions: Any,
                prior: LawPrior | None = None, seed: int = 0
                ) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """The samples of every preset of the mixture ``conditions``, in order: the
    network's inputs ``(n, n_obs)`` (with ``prior``'s extra features) and targets
    ``(n, 2)``: the expert's normalized action, or with ``prior`` the correction of
    the law's, ``clip((a_expert - a_law) / scale, -1, 1)``. Preset ``g``'s robots are
    reset with ``seed + 10_000 * (g + 1)`` (robot ``i`` with that plus ``i``)."""
    parts = [_group_data(pretraining, env_kwargs, c, prior, seed + 10_000 * (g + 1))
             for g, c in enumerate(mixture(conditions))]
    return (np.concatenate([x for x, _ in parts]), np.concatenate([y for _, y in parts]))


def _mean_action(policy: Any, obs: Any) -> Any:
    """PPO's mean action for (normalized) observations, as a differentiable tensor
    (SB3's own path from the observation to the Gaussian)."""
    return policy.get_distribution(obs).distribution.mean


def clone_expert(model: Any, inputs: NDArray[np.float32], targets: NDArray[np.float32],
                 pretraining: Pretraining, seed: int = 0) -> float:
    """Fit ``model``'s (PPO) mean action to ``targets`` for ``inputs``; its
    ``VecNormalize`` statistics (if any) become the inputs' first. Returns the final
    epoch's mean squared error (normalized actions). The log standard deviation and
    the value network are unchanged."""
    import torch

    norm = model.get_vec_normalize_env()
    if norm is not None:
        norm.obs_rms.mean = inputs.mean(axis=0).astype(np.float64)
        norm.obs_rms.var = inputs.var(axis=0).astype(np.float64)
        norm.obs_rms.count = float(len(inputs))
        inputs = norm.normalize_obs(inputs).astype(np.float32)
    policy = model.policy
    params = [*policy.mlp_extractor.policy_net.parameters(), *policy.action_net.parameters()]
    optimizer = torch.optim.Adam(params, lr=pretraining.learning_rate)
    x, y = torch.from_numpy(inputs), torch.from_numpy(targets)
    order = np.random.default_rng(seed)
    mse = float("nan")
    for epoch in range(pretraining.epochs):
        for group in optimizer.param_groups:
            group["lr"] = pretraining.learning_rate * (1.0 - epoch / pretraining.epochs)
        total = 0.0
        for rows in np.array_split(order.permutation(len(x)),
                                   max(1, len(x) // pretraining.batch_size)):
            index = torch.from_numpy(rows)
            loss = ((_mean_action(policy, x[index]) - y[index]) ** 2).mean()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            total += float(loss.detach()) * len(rows)
        mse = total / len(x)
    return mse


def pretrain(model: Any, pretraining: Pretraining, env_kwargs: Mapping[str, Any],
             conditions: Any, prior: LawPrior | None = None, seed: int = 0
             ) -> dict[str, Any]:
    """:func:`expert_data` then :func:`clone_expert`; returns what ``config.json``
    records: the settings, ``samples``, the final ``mse`` and ``seconds`` (wall)."""
    began = time.perf_counter()
    inputs, targets = expert_data(pretraining, env_kwargs, conditions, prior, seed)
    mse = clone_expert(model, inputs, targets, pretraining, seed)
    return {**pretraining.as_dict(), "samples": int(len(inputs)), "mse": round(mse, 6),
            "seconds": round(time.perf_counter() - began, 2)}
