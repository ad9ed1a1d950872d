"""Run an exported agent with ONNX Runtime: no torch, no Stable-Baselines3.

An agent exported by :func:`wmr_gym.sb3.export.export_onnx` (or ``wmr-gym
export``) is one ONNX graph from the *raw* observation to the action: the
observation normalization of training (``VecNormalize``'s running mean and
variance, and its clip) is inside it, then the policy's deterministic action,
clipped to ``[-1, 1]``. The graph's metadata carries the env options the agent
was trained with (observation layout, action mode), so it plugs into the
benchmark harness like a trained :class:`~wmr_gym.sb3.Agent`.

Needs the ``onnx`` extra (``onnxruntime``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["OnnxPolicy", "METADATA_KEY"]

#: Metadata key of the graph that holds the agent's name and env options (JSON).
METADATA_KEY = "wmr_gym"


class OnnxPolicy:
    """A policy that runs an exported agent with ONNX Runtime.

    Parameters
    ----------
    path : str or Path
        The ``.onnx`` file.
    threads : int
        Intra-op threads of the session (1: the latency of one robot's loop).

    Attributes
    ----------
    name : str
        The agent's name (from the file's metadata).
    env_kwargs : dict
        The env options the harness builds the env with (observation, action mode).
    """

    def __init__(self, path: str | Path, threads: int = 1) -> None:
        try:
            import onnxruntime as ort
        except ImportError as exc:  # pragma: no cover - depends on the install
            raise ImportError("OnnxPolicy needs onnxruntime (pip install 'wmr-gym[onnx]')"
                              ) from exc
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no ONNX file")
        options = ort.SessionOptions()
        options.intra_op_num_threads = threads
        options.inter_op_num_threads = 1
        try:
            self.session = ort.InferenceSession(str(path), options,
                                                providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own kinds for damaged files
            raise ValueError(f"{path}: not a loadable ONNX model ({exc})") from exc
        meta = self.session.get_modelmeta().custom_metadata_map.get(METADATA_KEY)
        info = json.loads(meta) if meta else {}
        self.name: str = info.get("name", path.stem)
        self.env_kwargs: dict[str, Any] = info.get("env_kwargs", {})
        #: The task it was trained on (tracking for files written before tasks existed).
        self.env_id: str = info.get("env_id", "wmr_gym/UnicycleTracking-v0")
        self.source = str(path)
        self.tracked_point_offset = 0.0
        (inp,) = self.session.get_inputs()
        self._input = inp.name
        self.n_obs = int(inp.shape[1])

    def predict(self, observation: NDArray[np.float32], state: Any = None,
                episode_start: Any = None, deterministic: bool = True
                ) -> tuple[NDArray[np.float32], Any]:
        """Actions in ``[-1, 1]^2`` for raw observations ``(n_obs,)`` or
        ``(n, n_obs)``, and ``None`` (SB3's ``predict``)."""
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        if obs.shape[-1] != self.n_obs or obs.ndim not in (1, 2):
            raise ValueError(f"observation: expected ({self.n_obs},) or (n, {self.n_obs}), "
                             f"got {obs.shape}")
        action = self.session.run(None, {self._input: obs[None] if single else obs})[0]
        return (action[0] if single else action), None

    def __call__(self, env: Any, scenario: Any = None) -> OnnxPolicy:
        """Harness factory: check the env's observation and return ``self``."""
        space = getattr(env, "single_observation_space", env.observation_space)
        if tuple(space.shape) != (self.n_obs,):
            raise ValueError(f"observation: {self.name!r} takes observations of shape "
                             f"({self.n_obs},), the env gives {space.shape}; build the env "
                             f"with its env_kwargs {self.env_kwargs}")
        return self
