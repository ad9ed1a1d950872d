"""Conversion between normalized actions in [-1, 1]^2 and SI commands (v, omega)."""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wmr_gym.core.jit import gufunc, jit
from wmr_gym.core.validation import check_positive, require
from wmr_gym.robot.kinematics import saturation_factor_scalar

__all__ = ["ActionMap", "ACTION_MODES"]

#: ``"absolute"``: the action is the command; ``"residual"``: it is added to the feedforward.
ACTION_MODES = ("absolute", "residual")


@jit
def requested_command_scalar(a_v: float, a_w: float, v_d: float, omega_d: float,
                             v_max: float, omega_max: float, residual: bool,
                             residual_scale: float) -> tuple[float, float]:
    """SI command that one action asks for, before any limit; actions are clipped
    to [-1, 1] first.

    Absolute mode: ``(v, omega) = a * (v_max, omega_max)``. Residual mode:
    ``(v, omega) = (v_d, omega_d) + residual_scale * a * (v_max, omega_max)``,
    which may leave the box.
    """
    a_v = min(1.0, max(-1.0, a_v))
    a_w = min(1.0, max(-1.0, a_w))
    if residual:
        return v_d + residual_scale * a_v * v_max, omega_d + residual_scale * a_w * omega_max
    return a_v * v_max, a_w * omega_max


@jit
def action_to_command_scalar(a_v: float, a_w: float, v_d: float, omega_d: float,
                             v_max: float, omega_max: float, residual: bool,
                             residual_scale: float) -> tuple[float, float]:
    """SI command for one action: :func:`requested_command_scalar`, scaled into the
    box with the curvature kept (only a residual command can leave it)."""
    v, w = requested_command_scalar(a_v, a_w, v_d, omega_d, v_max, omega_max, residual,
                                    residual_scale)
    if residual:
        f = saturation_factor_scalar(v, w, v_max, omega_max, 0.0, 0.0)
        return f * v, f * w
    return v, w


@gufunc(["void(float64[:], float64[:], float64, float64, boolean, float64, float64[:])"],
        "(n),(n),(),(),(),()->(n)")
def _request_gu(a, ff, v_max, omega_max, residual, scale, out):  # pragma: no cover
    out[0], out[1] = requested_command_scalar(a[0], a[1], ff[0], ff[1], v_max, omega_max,
                                              residual, scale)


@gufunc(["void(float64[:], float64[:], float64, float64, boolean, float64, float64[:])"],
        "(n),(n),(),(),(),()->(n)")
def _to_command_gu(a, ff, v_max, omega_max, residual, scale, out):  # pragma: no cover
    out[0], out[1] = action_to_command_scalar(a[0], a[1], ff[0], ff[1], v_max, omega_max,
                                              residual, scale)


@jit
def command_to_action_scalar(v: float, w: float, v_d: float, omega_d: float, v_max: float,
                             omega_max: float, residual: bool, residual_scale: float
                             ) -> tuple[float, float]:
    """Normalized action for one SI command (the inverse of :func:`action_to_command_scalar`).

    Absolute mode scales a command outside the box into it, curvature kept;
    the result is clipped to [-1, 1].
    """
    if residual:
        a_v = (v - v_d) / (residual_scale * v_max)
        a_w = (w - omega_d) / (residual_scale * omega_max)
    else:
        a_v = v / v_max
        a_w = w / omega_max
        peak = max(abs(a_v), abs(a_w))
        if peak > 1.0:
            a_v /= peak
            a_w /= peak
    return min(1.0, max(-1.0, a_v)), min(1.0, max(-1.0, a_w))


@gufunc(["void(float64[:], float64[:], float64, float64, boolean, float64, float64[:])"],
        "(n),(n),(),(),(),()->(n)")
def _to_action_gu(c, ff, v_max, omega_max, residual, scale, out):  # pragma: no cover
    out[0], out[1] = command_to_action_scalar(c[0], c[1], ff[0], ff[1], v_max, omega_max,
                                              residual, scale)


@dataclasses.dataclass(frozen=True)
class ActionMap:
    """How the env reads a normalized action.

    Parameters
    ----------
    v_max, omega_max
        Box limits [m/s, rad/s] that an action of magnitude 1 reaches.
    mode
        ``"absolute"`` or ``"residual"`` (see :data:`ACTION_MODES`).
    residual_scale
        Fraction of the limits that a residual action of 1 adds.
    """

    v_max: float
    omega_max: float
    mode: str = "absolute"
    residual_scale: float = 0.5

    def __post_init__(self) -> None:
        check_positive("ActionMap", "v_max", self.v_max)
        check_positive("ActionMap", "omega_max", self.omega_max)
        require(self.mode in ACTION_MODES, "ActionMap", "mode",
                f"must be one of {ACTION_MODES}, got {self.mode!r}")
        check_positive("ActionMap", "residual_scale", self.residual_scale)

    @property
    def residual(self) -> bool:
        """``True`` in residual mode."""
        return self.mode == "residual"

    def to_command(self, action: ArrayLike, feedforward: ArrayLike) -> NDArray[np.float64]:
        """SI commands for actions.

        Parameters
        ----------
        action : array_like, shape (..., 2)
            Normalized actions; clipped to [-1, 1].
        feedforward : array_like, shape (..., 2)
            ``(v_d, omega_d)`` [m/s, rad/s] (used in residual mode).

        Returns
        -------
        ndarray, shape (..., 2)
            ``(v, omega)`` [m/s, rad/s] inside the box.
        """
        return _to_command_gu(np.asarray(action, np.float64), np.asarray(feedforward, np.float64),
                              self.v_max, self.omega_max, self.residual, self.residual_scale)

    def request(self, action: ArrayLike, feedforward: ArrayLike) -> NDArray[np.float64]:
        """SI commands that actions ask for, before the box and wheel limits.

        Parameters
        ----------
        action : array_like, shape (..., 2)
            Normalized actions; clipped to [-1, 1].
        feedforward : array_like, shape (..., 2)
            ``(v_d, omega_d)`` [m/s, rad/s] (used in residual mode).

        Returns
        -------
        ndarray, shape (..., 2)
            ``(v, omega)`` [m/s, rad/s]; a residual command may leave the box.
        """
        return _request_gu(np.asarray(action, np.float64), np.asarray(feedforward, np.float64),
                           self.v_max, self.omega_max, self.residual, self.residual_scale)

    def to_action(self, command: ArrayLike, feedforward: ArrayLike) -> NDArray[np.float32]:
        """Normalized actions that produce ``command`` (the inverse of :meth:`to_command`).

        A command outside the box is first scaled into it with its curvature
        kept (absolute mode); residual actions are clipped to [-1, 1].

        Parameters
        ----------
        command : array_like, shape (..., 2)
            ``(v, omega)`` [m/s, rad/s].
        feedforward : array_like, shape (..., 2)
            ``(v_d, omega_d)``.

        Returns
        -------
        ndarray of float32, shape (..., 2)
        """
        return _to_action_gu(np.asarray(command, np.float64), np.asarray(feedforward, np.float64),
                             self.v_max, self.omega_max, self.residual,
                             self.residual_scale).astype(np.float32)
