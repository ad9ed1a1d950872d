"""The front that the single and the vector env share: options, spaces, the
action check and the parsing of ``reset``'s arguments.

Both envs run the same rules, so an action, a seed or a reset option that one
env accepts the other accepts too (with a batch axis), and each is checked
before anything (state, generators) changes.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray

from wmr_gym.core.jit import jit
from wmr_gym.core.validation import check_poses

__all__ = ["ENV_OPTIONS", "RESET_OPTIONS", "check_env_options", "observation_space",
           "action_space", "check_action", "check_open", "check_seed",
           "parse_pose_options", "parse_reset_options"]

#: Keyword arguments of both envs (besides ``render_mode``; the vector env adds
#: ``num_envs`` and ``autoreset_mode``).
ENV_OPTIONS = ("trajectory", "conditions", "robot", "dt", "v_max", "omega_max", "action_mode",
               "initial_error", "reward", "observation", "trajectory_kwargs", "residual_scale",
               "max_position_error", "warn_infeasible")

#: Keys of ``reset(options=...)``.
RESET_OPTIONS = ("initial_pose",)


def check_env_options(owner: str, options: Mapping[str, Any],
                      valid: tuple[str, ...] = ENV_OPTIONS) -> None:
    """Reject keyword arguments that are not ``valid`` (the task's options)."""
    unknown = sorted(set(options) - set(valid))
    if unknown:
        raise ValueError(f"{owner}: unknown option(s) {unknown}; valid options are "
                         f"{sorted((*valid, 'render_mode'))}")


def observation_space(sim: Any) -> spaces.Box:
    """The flat ``float32`` observation Box of a simulator (see the env docstring)."""
    layout = sim.layout
    v_b, w_b, p_b = sim.observation_bounds
    high = np.zeros(layout.size, dtype=np.float64)
    high[layout.error] = (sim.error_bound, sim.error_bound, np.pi)
    high[layout.feedforward] = (v_b, w_b)
    preview = high[layout.preview].reshape(-1, 3)
    preview[:] = (p_b, p_b, np.pi)
    high[layout.preview] = preview.ravel()
    high[layout.previous_action] = 1.0
    high = high.astype(np.float32)
    return spaces.Box(-high, high, dtype=np.float32)


def action_space() -> spaces.Box:
    """The normalized action Box ``[-1, 1]^2`` (float32)."""
    return spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)


@jit
def _finite_float64(a, out):  # pragma: no cover - compiled
    """Copy ``a`` into ``out`` (float64) in one pass; whether all values are finite."""
    finite = True
    for j in range(a.size):
        x = np.float64(a.flat[j])
        out.flat[j] = x
        finite &= math.isfinite(x)
    return finite


def check_action(action: ArrayLike, batch: tuple[int, ...] = ()) -> NDArray[np.float64]:
    """Validate actions of shape ``(*batch, 2)``: real numbers (not bool, not
    complex), finite. Returns them as a new C-contiguous float64 array.

    Raises
    ------
    ValueError
        Naming the action and what is wrong; the caller has changed nothing.
    """
    if type(action) is np.ndarray:
        a = action
    else:
        try:
            a = np.asarray(action)
        except (TypeError, ValueError) as exc:  # ragged sequences
            raise ValueError(f"action: expected {(*batch, 2)} real numbers, got "
                             f"{type(action).__name__} {action!r} ({exc}); the env state is "
                             f"unchanged") from None
    shape = (*batch, 2)
    if a.dtype.kind not in "iuf":
        raise ValueError(f"action: expected {shape} real numbers, got dtype {a.dtype} "
                         f"({type(action).__name__}); the env state is unchanged")
    if a.shape != shape:
        raise ValueError(f"action: expected shape {(*batch, 2)}, got {a.shape}; the env "
                         f"state is unchanged")
    if not batch:  # one action: two Python floats are checked faster than an array
        v, w = float(a[0]), float(a[1])
        if not (math.isfinite(v) and math.isfinite(w)):
            raise ValueError(f"action: must be finite, got {action!r}; the env state is "
                             f"unchanged")
        return np.array((v, w))
    out = np.empty(a.shape)
    if a.dtype in (np.float32, np.float64) and a.flags.c_contiguous:
        finite = _finite_float64(a, out)  # one compiled pass instead of a conversion and a check
    else:
        out[...] = a
        finite = bool(np.isfinite(out).all())
    if not finite:
        raise ValueError(f"action: must be finite, got {action!r}; the env state is unchanged")
    return out


def check_open(closed: bool, method: str) -> None:
    """Raise ``gymnasium.error.ClosedEnvironmentError`` for ``method`` of a closed env."""
    if closed:
        raise gym.error.ClosedEnvironmentError(f"{method}: the env is closed; make a new one")


def check_seed(seed: Any, n: int | None = None) -> list[int | None] | int | None:
    """Validate ``reset``'s seed: ``None`` or an integer >= 0 (Python or numpy);
    for a vector env of ``n`` rows also a sequence of ``n`` of those."""
    def one(s: Any) -> int | None:
        if s is None:
            return None
        if not isinstance(s, numbers.Integral) or isinstance(s, (bool, np.bool_)) or s < 0:
            raise ValueError(f"seed: must be None or an integer >= 0, got {s!r}")
        return int(s)

    if n is None or seed is None or isinstance(seed, numbers.Integral):
        return one(seed)
    if isinstance(seed, (str, bytes, Mapping)) or not hasattr(seed, "__len__"):
        raise ValueError(f"seed: expected an integer or {n} seeds, got {seed!r}")
    if len(seed) != n:
        raise ValueError(f"seed: expected {n} seeds, got {len(seed)}")
    return [one(s) for s in seed]


def parse_pose_options(options: Mapping[str, Any] | None, n: int | None = None,
                       keys: tuple[str, ...] = RESET_OPTIONS
                       ) -> dict[str, NDArray[np.float64] | None]:
    """The poses of ``reset(options=...)``: ``{"<key>s": poses or None}`` for each
    of ``keys`` (``"initial_pose"`` -> ``"initial_poses"``), the simulator's
    ``reset`` arguments.

    Each option is ``(x, y, theta)`` [m, m, rad], finite; the vector env
    (``n`` rows) also takes ``(n, 3)``. Poses come back as ``(1, 3)``
    (single env) or ``(n, 3)``.
    """
    out: dict[str, NDArray[np.float64] | None] = {f"{k}s": None for k in keys}
    if options is None:
        return out
    if not isinstance(options, Mapping):
        raise ValueError(f"reset options: expected a dict, got {type(options).__name__}")
    unknown = sorted(set(options) - set(keys))
    if unknown:
        raise ValueError(f"reset options: unknown key(s) {unknown}; valid: {list(keys)}")
    for key in keys:
        pose = options.get(key)
        if pose is None:
            continue
        p = check_poses(key, pose, ((3,),) if n is None else ((3,), (n, 3)))
        out[f"{key}s"] = np.array(np.broadcast_to(p, (1 if n is None else n, 3)))
    return out


def parse_reset_options(options: Mapping[str, Any] | None, n: int | None = None
                        ) -> NDArray[np.float64] | None:
    """The tracking env's start poses of ``reset(options=...)`` (``(1, 3)`` or
    ``(n, 3)``), or ``None`` for random ones (see :func:`parse_pose_options`)."""
    return parse_pose_options(options, n)["initial_poses"]
