"""Export a trained agent to ONNX, its observation normalization included.

The graph maps the *raw* observation ``(batch, n_obs)`` to the action
``(batch, 2)``: ``clip((obs - mean) / sqrt(var + eps), -clip_obs, clip_obs)``
with the agent's ``VecNormalize`` statistics, then the policy's deterministic
action (PPO: the Gaussian's mean; SAC: ``tanh`` of the actor's mean; TD3: the
actor), clipped to ``[-1, 1]``: what :meth:`~wmr_gym.sb3.Agent.predict`
returns. Run it with :class:`wmr_gym.controllers.onnx_policy.OnnxPolicy` (onnxruntime, no
torch). Needs the ``rl`` and ``onnx`` extras.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from wmr_gym.controllers.agent import Agent
from wmr_gym.controllers.onnx_policy import METADATA_KEY
from wmr_gym.core.outputs import atomic_path, portable_path

__all__ = ["export_onnx"]


def _graph(agent: Agent) -> Any:
    import torch

    policy = agent.model.policy
    vn = agent.vec_normalize
    n_obs = agent.model.observation_space.shape[0]
    if vn is not None and getattr(vn, "norm_obs", True):
        mean = np.asarray(vn.obs_rms.mean, dtype=np.float64)
        std = np.sqrt(np.asarray(vn.obs_rms.var, dtype=np.float64) + vn.epsilon)
        clip = float(vn.clip_obs)
    else:
        mean, std, clip = np.zeros(n_obs), np.ones(n_obs), float("inf")

    class Deterministic(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.policy = policy
            self.register_buffer("mean", torch.tensor(mean, dtype=torch.float32))
            self.register_buffer("std", torch.tensor(std, dtype=torch.float32))
            self.clip = clip

        def forward(self, obs: Any) -> Any:
            x = (obs - self.mean) / self.std
            if np.isfinite(self.clip):
                x = torch.clamp(x, -self.clip, self.clip)
            return torch.clamp(self.policy._predict(x, deterministic=True), -1.0, 1.0)

    return Deterministic().eval(), n_obs


def export_onnx(agent: Agent, path: str | Path) -> Path:
    """Write ``agent`` as one ONNX graph to ``path`` (atomically); returns it.

    The graph's metadata holds the agent's name and env options, so
    :class:`~wmr_gym.controllers.onnx_policy.OnnxPolicy` runs it in the harness with the
    env it was trained on.
    """
    import onnx
    import torch

    path = Path(path)
    if path.suffix != ".onnx":
        raise ValueError(f"path: must end in .onnx, got {path}")
    if not path.parent.is_dir():
        raise ValueError(f"path: no folder {path.parent}")
    module, n_obs = _graph(agent)
    validate = torch.distributions.Distribution._validate_args
    with atomic_path(path, suffix=".onnx") as tmp:
        # the graph is the deterministic action: the distributions' argument checks
        # (data-dependent branches) are not part of it
        torch.distributions.Distribution.set_default_validate_args(False)
        try:
            with warnings.catch_warnings(), torch.no_grad():
                warnings.simplefilter("ignore", (DeprecationWarning, FutureWarning, UserWarning,
                                                 torch.jit.TracerWarning))
                torch.onnx.export(module, (torch.zeros(1, n_obs),), str(tmp), dynamo=False,
                                  input_names=["obs"], output_names=["action"],
                                  dynamic_axes={"obs": {0: "batch"}, "action": {0: "batch"}})
        finally:
            torch.distributions.Distribution.set_default_validate_args(validate)
        model = onnx.load(str(tmp))
        entry = model.metadata_props.add()
        entry.key = METADATA_KEY
        entry.value = json.dumps({"name": agent.name, "env_kwargs": agent.env_kwargs,
                                  "env_id": agent.env_id,
                                  "source": portable_path(agent.source)})
        onnx.save(model, str(tmp))
    return path
