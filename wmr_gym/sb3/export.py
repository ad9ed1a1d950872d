"""Export a trained agent to ONNX, its observation normalization included.

The graph maps the *raw* observation ``(batch, n_obs)`` to the action
``(batch, 2)``: ``clip((obs - mean) / sqrt(var + eps), -clip_obs, clip_obs)``
with the agent's ``VecNormalize`` statistics, then the policy's deterministic
action (PPO: the Gaussian's mean; SAC: ``tanh`` of the actor's mean; TD3: the
actor), clipped to ``[-1, 1]``: what :meth:`~wmr_gym.sb3.Agent.predict`
returns. An agent trained on a prior (:mod:`wmr_gym.controllers.prior`) is exported as its
network, with the prior in the metadata: the law is a few array operations that
:class:`~wmr_gym.controllers.onnx_policy.OnnxPolicy` runs beside the graph, so the two
together return what the agent does. Run it with
:class:`wmr_gym.controllers.onnx_policy.OnnxPolicy` (onnxruntime, no torch). Needs the
``rl`` and ``onnx`` extras.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from wmr_gym.controllers.agent import Agent
from wmr_gym.controllers.onnx_policy import METADATA_KEY, graph_digest
from wmr_gym.core.outputs import atomic_path, portable_path

__all__ = ["export_onnx", "check_export_target"]


def check_export_target(path: str | Path, what: str = "path") -> Path:
    """Check that ``path`` may receive an export; returns it.

    It must end in ``.onnx``, lie in an existing folder, and be new or an
    earlier export of wmr-gym (an ONNX file with our metadata): a file of the
    user's is never overwritten.

    Raises
    ------
    ValueError
        Naming ``what`` and the path.
    """
    path = Path(path)
    if path.suffix != ".onnx":
        raise ValueError(f"{what}: must end in .onnx, got {path}")
    if not path.parent.is_dir():
        raise ValueError(f"{what}: no folder {path.parent}")
    if path.is_symlink() or (path.exists() and not path.is_file()):
        raise ValueError(f"{what}: {path} is not a plain file; not overwritten")
    if path.exists() and not _is_our_export(path):
        raise ValueError(f"{what}: {path} is not an export of wmr-gym (no {METADATA_KEY!r} "
                         "metadata); not overwritten, choose another path")
    return path


def _is_our_export(path: Path) -> bool:
    import onnx

    try:
        model = onnx.load(str(path), load_external_data=False)
    except Exception:  # onnx raises protobuf's DecodeError and others for foreign bytes
        return False
    return any(entry.key == METADATA_KEY for entry in model.metadata_props)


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


def export_onnx(agent: Agent, path: str | Path,
                check: Callable[[Path], None] | None = None) -> Path:
    """Write ``agent`` as one ONNX graph to ``path`` (atomically); returns it.

    The graph's metadata holds the agent's name and env options, so
    :class:`~wmr_gym.controllers.onnx_policy.OnnxPolicy` runs it in the harness with the
    env it was trained on, and the digest of the graph, which it checks on load.

    ``path`` must pass :func:`check_export_target`. ``check``, if given, is
    called with the finished temporary file before it replaces ``path``; if
    it raises, ``path`` is left as it was (an earlier export survives).
    """
    import onnx
    import torch

    path = check_export_target(path)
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
        digest = graph_digest(model.SerializeToString())
        entry = model.metadata_props.add()
        entry.key = METADATA_KEY
        entry.value = json.dumps({"name": agent.name, "env_kwargs": agent.env_kwargs,
                                  "env_id": agent.env_id,
                                  "source": portable_path(agent.source),
                                  "graph_sha256": digest,
                                  **({"prior": agent.prior.as_dict()} if agent.prior else {})})
        onnx.save(model, str(tmp))
        if check is not None:
            check(tmp)
    return path
