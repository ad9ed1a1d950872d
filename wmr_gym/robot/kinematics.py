"""Unicycle kinematics, the body-frame tracking error and velocity saturation.

Equations: ``docs/math.md`` §1, §3, §6 and §9.

Public functions broadcast over leading batch axes: poses are ``(..., 3)``
arrays ``(x [m], y [m], theta [rad])``, velocities ``(...,)`` arrays in m/s
and rad/s. The scalar ``*_scalar`` functions are the single implementation;
the environment kernel calls them directly.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wmr_gym.core.jit import gufunc, jit, lane_jit
from wmr_gym.core.trig import sinc_cos_scalar

__all__ = [
    "wrap_angle",
    "EXACT_WRAP_ABOVE",
    "unicycle_step",
    "tracking_error",
    "error_dynamics",
    "point_b",
    "wheel_speeds",
    "body_velocity",
    "saturation_factor",
    "saturate_velocity",
]

_TWO_PI = 2.0 * math.pi
_INV_TWO_PI = 1.0 / _TWO_PI

#: Beyond this ``|angle|`` [rad] :func:`wrap_angle` reduces exactly (the C
#: library's sine and cosine reduce any finite float exactly); within it the
#: compiled formula is within 1e-13 rad of that.
EXACT_WRAP_ABOVE = 1e3


@jit
def wrap_angle_scalar(angle: float) -> float:
    """Wrap one angle to ``(-pi, pi]`` (angles already inside are returned as they are).

    Outside, ``angle - 2 pi n`` with ``n = ceil((angle - pi) / (2 pi))`` (no
    ``fmod`` and no division: this runs several times per step in the kernel).
    """
    if -math.pi < angle <= math.pi:
        return angle
    r = angle - _TWO_PI * math.ceil((angle - math.pi) * _INV_TWO_PI)
    if r > math.pi:  # the quotient may round across a boundary
        r -= _TWO_PI
    elif r <= -math.pi:
        r += _TWO_PI
    return r


@gufunc(["void(float64, float64[:])"], "()->()")
def _wrap_angle_gu(angle, out):  # pragma: no cover - compiled
    out[0] = wrap_angle_scalar(angle)


def wrap_angle(angle: ArrayLike) -> NDArray[np.float64]:
    """Wrap angles to ``(-pi, pi]``; same result as ``atan2(sin a, cos a)``.

    Every finite float is wrapped into ``(-pi, pi]``: up to
    :data:`EXACT_WRAP_ABOVE` by the kernel's formula (:func:`wrap_angle_scalar`,
    within 1e-13 rad of the exact residue), beyond it exactly. ``inf`` and
    ``nan`` give ``nan``.

    Parameters
    ----------
    angle : array_like, shape (...)
        Angles [rad].

    Returns
    -------
    ndarray, shape (...)
        Wrapped angles [rad].
    """
    a = np.asarray(angle, dtype=np.float64)
    large = ~(np.abs(a) <= EXACT_WRAP_ABOVE)  # nan and inf included
    if not large.any():
        return _wrap_angle_gu(a)
    out = np.array(_wrap_angle_gu(np.where(large, 0.0, a)))
    out[large] = [_wrap_exactly(x) for x in a[large]]
    return out


def _wrap_exactly(angle: float) -> float:
    """One angle wrapped to ``(-pi, pi]`` through ``math``'s exact argument reduction."""
    if not math.isfinite(angle):
        return math.nan
    r = math.atan2(math.sin(angle), math.cos(angle))
    return math.pi if r == -math.pi else r


@jit(inline="always")  # numba-IR inlined: LLVM kept it as a call in the kernel's substep loop
def unicycle_step_cs_scalar(
    x: float, y: float, c: float, s: float, v: float, omega: float, dt: float
) -> tuple[float, float, float, float]:
    """Exact zero-order-hold step (docs/math.md §1) with the heading given
    as ``(c, s) = (cos theta, sin theta)``; returns ``x, y`` and the new ``(c, s)``.

    The heading is turned by rotations (angle addition), so that a step needs
    no sine or cosine of ``theta`` itself; ``theta`` advances by ``omega dt``.
    """
    half = 0.5 * omega * dt
    sinc, ch = sinc_cos_scalar(half)
    return unicycle_turn_scalar(x, y, c, s, v, dt, half, sinc, ch)


@jit
def unicycle_turn_scalar(
    x: float, y: float, c: float, s: float, v: float, dt: float, half: float, sinc: float,
    ch: float,
) -> tuple[float, float, float, float]:
    """:func:`unicycle_step_cs_scalar` given the half turn ``half = omega dt / 2``
    [rad] and ``(sinc, ch) = (sin(half) / half, cos(half))``."""
    sh = half * sinc
    cm = c * ch - s * sh  # cos and sin of the mid-period heading theta + half
    sm = s * ch + c * sh
    dist = v * dt * sinc
    return x + dist * cm, y + dist * sm, cm * ch - sm * sh, sm * ch + cm * sh


@jit
def unicycle_step_scalar(
    x: float, y: float, theta: float, v: float, omega: float, dt: float
) -> tuple[float, float, float]:
    """Exact zero-order-hold step of the unicycle (docs/math.md §1)."""
    x, y, _, _ = unicycle_step_cs_scalar(x, y, math.cos(theta), math.sin(theta), v, omega, dt)
    return x, y, theta + omega * dt


@gufunc(["void(float64[:], float64, float64, float64, float64[:])"], "(n),(),(),()->(n)")
def _unicycle_step_gu(pose, v, omega, dt, out):  # pragma: no cover - compiled
    out[0], out[1], out[2] = unicycle_step_scalar(pose[0], pose[1], pose[2], v, omega, dt)


def unicycle_step(pose: ArrayLike, v: ArrayLike, omega: ArrayLike, dt: float
                  ) -> NDArray[np.float64]:
    """Advance poses by one period of constant inputs, exactly (no Euler error).

    Parameters
    ----------
    pose : array_like, shape (..., 3)
        Poses ``(x, y, theta)`` [m, m, rad].
    v : array_like, shape (...)
        Driving velocity [m/s], constant over the period.
    omega : array_like, shape (...)
        Steering velocity [rad/s], constant over the period.
    dt : float
        Period ``T`` [s].

    Returns
    -------
    ndarray, shape (..., 3)
        Poses after ``dt``; ``theta`` is not wrapped.
    """
    pose = np.asarray(pose, dtype=np.float64)
    if pose.shape[-1:] != (3,):
        raise ValueError(f"pose must have shape (..., 3), got {pose.shape}")
    return _unicycle_step_gu(pose, np.asarray(v, np.float64), np.asarray(omega, np.float64),
                             float(dt))


@jit
def tracking_error_cs_scalar(
    x: float, y: float, c: float, s: float, theta: float, x_d: float, y_d: float,
    theta_d: float,
) -> tuple[float, float, float]:
    """Body-frame error of docs/math.md §3 with ``(c, s) = (cos theta, sin theta)``."""
    dx = x_d - x
    dy = y_d - y
    return c * dx + s * dy, -s * dx + c * dy, wrap_angle_scalar(theta_d - theta)


@jit
def tracking_error_scalar(
    x: float, y: float, theta: float, x_d: float, y_d: float, theta_d: float
) -> tuple[float, float, float]:
    """Body-frame error ``(e1, e2, e3)`` of docs/math.md §3."""
    return tracking_error_cs_scalar(x, y, math.cos(theta), math.sin(theta), theta, x_d, y_d,
                                    theta_d)


@gufunc(["void(float64[:], float64[:], float64[:])"], "(n),(n)->(n)")
def _tracking_error_gu(pose, pose_d, out):  # pragma: no cover - compiled
    out[0], out[1], out[2] = tracking_error_scalar(
        pose[0], pose[1], pose[2], pose_d[0], pose_d[1], pose_d[2]
    )


def tracking_error(pose: ArrayLike, pose_d: ArrayLike) -> NDArray[np.float64]:
    """Tracking error in the robot frame, ``e = R(theta)^T (q_d - q)``.

    Parameters
    ----------
    pose : array_like, shape (..., 3)
        Robot poses ``(x, y, theta)``.
    pose_d : array_like, shape (..., 3)
        Reference poses ``(x_d, y_d, theta_d)``.

    Returns
    -------
    ndarray, shape (..., 3)
        ``(e1, e2, e3)``: ``e1`` [m] along the heading, ``e2`` [m] to the left,
        ``e3 = theta_d - theta`` [rad] wrapped to ``(-pi, pi]``.
    """
    pose = np.asarray(pose, dtype=np.float64)
    pose_d = np.asarray(pose_d, dtype=np.float64)
    if pose.shape[-1:] != (3,) or pose_d.shape[-1:] != (3,):
        raise ValueError(f"poses must have shape (..., 3), got {pose.shape} and {pose_d.shape}")
    return _tracking_error_gu(pose, pose_d)


def error_dynamics(e: ArrayLike, v: ArrayLike, omega: ArrayLike, v_d: ArrayLike,
                   omega_d: ArrayLike) -> NDArray[np.float64]:
    """Time derivative of the body-frame error (docs/math.md §3).

    ``de1 = v_d cos e3 - v + e2 omega``, ``de2 = v_d sin e3 - e1 omega``,
    ``de3 = omega_d - omega``.

    Parameters
    ----------
    e : array_like, shape (..., 3)
        Error ``(e1, e2, e3)``.
    v, omega : array_like, shape (...)
        Robot velocities [m/s, rad/s].
    v_d, omega_d : array_like, shape (...)
        Reference velocities [m/s, rad/s].

    Returns
    -------
    ndarray, shape (..., 3)
        ``de/dt`` [m/s, m/s, rad/s].
    """
    e = np.asarray(e, dtype=np.float64)
    e1, e2, e3 = e[..., 0], e[..., 1], e[..., 2]
    return np.stack(
        [v_d * np.cos(e3) - v + e2 * omega, v_d * np.sin(e3) - e1 * omega,
         np.broadcast_to(np.asarray(omega_d) - omega, e1.shape)],
        axis=-1,
    )


def point_b(pose: ArrayLike, b: float) -> NDArray[np.float64]:
    """Position of point B at distance ``b`` [m] ahead of the axle (§6).

    Parameters
    ----------
    pose : array_like, shape (..., 3)
    b : float

    Returns
    -------
    ndarray, shape (..., 2)
        ``(x + b cos theta, y + b sin theta)`` [m].
    """
    pose = np.asarray(pose, dtype=np.float64)
    return pose[..., :2] + b * np.stack([np.cos(pose[..., 2]), np.sin(pose[..., 2])], axis=-1)


def wheel_speeds(v: ArrayLike, omega: ArrayLike, wheel_radius: float, track_width: float
                 ) -> NDArray[np.float64]:
    """Wheel angular speeds ``(omega_R, omega_L)`` [rad/s] for body velocities.

    Inverse of ``v = r (omega_R + omega_L) / 2``, ``omega = r (omega_R - omega_L) / d``.

    Returns
    -------
    ndarray, shape (..., 2)
    """
    v = np.asarray(v, dtype=np.float64)
    omega = np.asarray(omega, dtype=np.float64)
    half = 0.5 * track_width * omega
    return np.stack([(v + half) / wheel_radius, (v - half) / wheel_radius], axis=-1)


def body_velocity(wheels: ArrayLike, wheel_radius: float, track_width: float
                  ) -> NDArray[np.float64]:
    """Body velocities ``(v, omega)`` from wheel speeds ``(..., 2)`` (§1).

    Returns
    -------
    ndarray, shape (..., 2)
        ``v`` [m/s], ``omega`` [rad/s].
    """
    w = np.asarray(wheels, dtype=np.float64)
    r = wheel_radius
    return np.stack([r * (w[..., 0] + w[..., 1]) / 2.0,
                     r * (w[..., 0] - w[..., 1]) / track_width], axis=-1)


@lane_jit
def saturation_factor_scalar(
    v: float, omega: float, v_max: float, omega_max: float, rim_speed_max: float,
    track_width: float,
) -> float:
    """Largest factor in (0, 1] that brings ``(v, omega)`` inside the limits.

    The limits are the box ``|v| <= v_max``, ``|omega| <= omega_max`` and, when
    ``rim_speed_max > 0``, the wheel diamond ``|v| + |omega| d / 2 <= r w_max``.
    """
    f = 1.0
    # the max() keeps divisions that the compiler may evaluate early away from 0
    av = max(abs(v), 1e-300)
    aw = max(abs(omega), 1e-300)
    if av > v_max:
        f = v_max / av
    if aw * f > omega_max:
        f = omega_max / aw
    if rim_speed_max > 0.0:
        rim = av + 0.5 * track_width * aw
        if rim * f > rim_speed_max:
            f = rim_speed_max / rim
    return f


@gufunc(["void(float64, float64, float64, float64, float64, float64, float64[:])"],
        "(),(),(),(),(),()->()")
def _saturation_factor_gu(v, omega, v_max, omega_max, rim, d, out):  # pragma: no cover
    out[0] = saturation_factor_scalar(v, omega, v_max, omega_max, rim, d)


def saturation_factor(v: ArrayLike, omega: ArrayLike, v_max: float, omega_max: float,
                      rim_speed_max: float = 0.0, track_width: float = 0.0
                      ) -> NDArray[np.float64]:
    """Curvature-preserving saturation factor (docs/math.md §8).

    Parameters
    ----------
    v, omega : array_like, shape (...)
        Commanded velocities [m/s, rad/s].
    v_max, omega_max : float
        Box limits [m/s, rad/s].
    rim_speed_max : float
        Largest wheel rim speed ``r * wheel_speed_max`` [m/s]; ``0`` disables
        the wheel diamond.
    track_width : float
        ``d`` [m].

    Returns
    -------
    ndarray, shape (...)
        Factor ``s`` in (0, 1]; ``(s v, s omega)`` is feasible, same curvature.
    """
    return _saturation_factor_gu(np.asarray(v, np.float64), np.asarray(omega, np.float64),
                                 v_max, omega_max, rim_speed_max, track_width)


def saturate_velocity(v: ArrayLike, omega: ArrayLike, v_max: float, omega_max: float,
                      rim_speed_max: float = 0.0, track_width: float = 0.0
                      ) -> NDArray[np.float64]:
    """Scale ``(v, omega)`` by :func:`saturation_factor`; returns shape ``(..., 2)``."""
    v = np.asarray(v, np.float64)
    omega = np.asarray(omega, np.float64)
    f = saturation_factor(v, omega, v_max, omega_max, rim_speed_max, track_width)
    return np.stack([f * v, f * omega], axis=-1)
