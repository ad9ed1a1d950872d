"""Run an exported agent with ONNX Runtime: no torch, no Stable-Baselines3.

An agent exported by :func:`wmr_gym.sb3.export.export_onnx` (or ``wmr-gym
export``) is one ONNX graph from the *raw* observation to the action: the
observation normalization of training (``VecNormalize``'s running mean and
variance, and its clip) is inside it, then the policy's deterministic action,
clipped to ``[-1, 1]``. The graph's metadata carries the env options the agent
was trained with (observation layout, action mode), so it plugs into the
benchmark harness like a trained :class:`~wmr_gym.sb3.Agent`, and the law an agent
trained on a prior corrects (:mod:`wmr_gym.controllers.prior`): the law runs here, in
numpy, beside the graph, and the action is ``clip(a_law + scale * a_graph, -1, 1)``
as in training.

The metadata also holds a SHA-256 digest of the model without its metadata
(:func:`graph_digest`): a file changed after export (one byte flipped in a
weight) is refused on load instead of acting differently.

Needs the ``onnx`` extra (``onnxruntime``).
"""

from __future__ import annotations

import hashlib
import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from wmr_gym.controllers.prior import (
    BoundPrior,
    LawPrior,
    bind_policy,
    extra_features,
    require_bound,
)

__all__ = ["OnnxPolicy", "METADATA_KEY", "graph_digest", "read_export_metadata"]

#: Metadata key of the graph that holds the agent's name and env options (JSON).
METADATA_KEY = "wmr_gym"

#: Field number of ``ModelProto.metadata_props`` (onnx.proto).
_METADATA_FIELD = 14

#: The metadata's entries and their types.
_METADATA_TYPES: dict[str, type] = {"name": str, "env_kwargs": dict, "env_id": str,
                                    "source": str, "graph_sha256": str, "prior": dict}


def _varint(data: bytes, i: int) -> tuple[int, int]:
    """The protobuf varint at ``data[i:]`` and the index after it."""
    value = shift = 0
    while True:
        if i >= len(data):
            raise ValueError("cut in a varint")
        byte = data[i]
        i += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if not byte & 0x80:
            return value, i


def graph_digest(model: bytes) -> str:
    """SHA-256 (hex) of a serialized ``ModelProto`` without its metadata entries.

    The top-level fields are hashed in file order, ``metadata_props`` (field
    14) left out, so the digest can be stored in the metadata it ignores.

    Raises
    ------
    ValueError
        If ``model`` is not a well-formed protobuf message.
    """
    digest = hashlib.sha256()
    i = 0
    while i < len(model):
        start = i
        tag, i = _varint(model, i)
        wire = tag & 7
        if wire == 0:
            _, i = _varint(model, i)
        elif wire == 2:
            size, i = _varint(model, i)
            i += size
        elif wire in (1, 5):
            i += 8 if wire == 1 else 4
        else:
            raise ValueError(f"unknown wire type {wire}")
        if i > len(model):
            raise ValueError("cut in a field")
        if tag >> 3 != _METADATA_FIELD:
            digest.update(model[start:i])
    return digest.hexdigest()


def read_export_metadata(path: Path, entry: str | None) -> dict[str, Any]:
    """The checked metadata of an export at ``path`` whose raw entry is ``entry``
    (``{}`` for a graph without one: a model of the user's own).

    Raises
    ------
    ValueError
        Naming the file and the entry: not JSON, not an object, an entry of
        the wrong type, or a digest that does not match the file.
    """
    if entry is None:  # a graph of the user's own: the defaults apply
        return {}
    try:
        info = json.loads(entry)
    except ValueError as exc:
        raise ValueError(f"{path}: metadata {METADATA_KEY!r} is not JSON ({exc})") from None
    if not isinstance(info, dict):
        raise ValueError(f"{path}: metadata {METADATA_KEY!r} must be a JSON object, got "
                         f"{type(info).__name__}")
    for key, kind in _METADATA_TYPES.items():
        if key in info and not isinstance(info[key], kind):
            raise ValueError(f"{path}: metadata {METADATA_KEY}.{key} must be "
                             f"{kind.__name__}, got {type(info[key]).__name__}")
    expected = info.get("graph_sha256")
    if expected is None:
        warnings.warn(f"{path}: exported without a graph digest (before wmr-gym 0.1.0); "
                      "its weights cannot be checked", UserWarning, stacklevel=3)
    else:
        try:
            found = graph_digest(path.read_bytes())
        except ValueError as exc:
            raise ValueError(f"{path}: not a well-formed ONNX file ({exc})") from None
        if found != expected:
            raise ValueError(f"{path}: the graph's digest {found[:12]}... differs from the "
                             f"one recorded at export ({expected[:12]}...): the file was "
                             "changed after export")
    return info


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
        info = read_export_metadata(
            path, self.session.get_modelmeta().custom_metadata_map.get(METADATA_KEY))
        self.name: str = info.get("name", path.stem)
        self.env_kwargs: dict[str, Any] = info.get("env_kwargs", {})
        #: The task it was trained on (tracking for files written before tasks existed).
        self.env_id: str = info.get("env_id", "wmr_gym/UnicycleTracking-v0")
        self.source = str(path)
        self.tracked_point_offset = 0.0
        try:
            #: The law the graph's action corrects (``None``: the graph's action is applied).
            self.prior = LawPrior.from_value(info.get("prior"))
        except ValueError as exc:
            raise ValueError(f"{path}: metadata {METADATA_KEY}.prior: {exc}") from None
        #: The prior built by :meth:`__call__` or :meth:`with_law`.
        self.bound: BoundPrior | None = None
        (inp,) = self.session.get_inputs()
        self._input = inp.name
        #: The env's observation size (the graph's input less the prior's features).
        self.n_obs = int(inp.shape[1]) - extra_features(self.prior)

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
        bound = None if self.prior is None else require_bound(self.bound,
                                                             f"policy {self.name!r}")
        batch = obs[None] if single else obs
        net_obs = batch if bound is None else bound.network_input(batch)
        action = self.session.run(None, {self._input: net_obs})[0]
        action = action[0] if single else action
        if bound is not None:
            action = bound.correct(obs, action)
        return action, None

    def with_law(self, layout: Any, action_map: Any, conditions: Any = "realistic"
                 ) -> OnnxPolicy:
        """This policy with its prior's law built for a robot's observation ``layout``
        and ``action_map``, with the gains for ``conditions`` (a preset, where the prior
        has per-preset gains): a robot's loop has no env to call it with
        (docs/robot_loop.md). Without a prior, ``self``."""
        return bind_policy(self, lambda prior: prior.bind(layout, action_map, conditions))

    def __call__(self, env: Any, scenario: Any = None) -> OnnxPolicy:
        """Harness factory: check the env's observation and return ``self``."""
        space = getattr(env, "single_observation_space", env.observation_space)
        if tuple(space.shape) != (self.n_obs,):
            raise ValueError(f"observation: {self.name!r} takes observations of shape "
                             f"({self.n_obs},), the env gives {space.shape}; build the env "
                             f"with its env_kwargs {self.env_kwargs}")
        return bind_policy(self, lambda prior: prior.bind_env(env))
