"""The prediction model of :mod:`wmr_gym.controllers.mpc`, compiled: the exact
zero-order-hold rollout from the robot's own frame with its Jacobian, and the
reference's inputs from its preview poses. Shared by the real-time iteration
and the IPOPT reference (:mod:`wmr_gym.controllers.mpc_ipopt`).
"""

from __future__ import annotations

import math

import numpy as np

from wmr_gym.core.jit import fresh_jit
from wmr_gym.core.trig import sinc_cos_scalar

__all__ = ["reference_inputs", "residuals"]


@fresh_jit
def _sinc_and_slope(h):  # pragma: no cover - compiled
    """``sin(h) / h`` and its derivative, smooth through 0."""
    sinc, cos = sinc_cos_scalar(h)
    if abs(h) > 0.25:
        return sinc, (cos - sinc) / h
    q = h * h
    slope = h * (-1.0 / 3.0 + q * (1.0 / 30.0 + q * (-1.0 / 840.0 + q * (
        1.0 / 45360.0 + q * (-1.0 / 3991680.0 + q / 518918400.0)))))
    return sinc, slope


@fresh_jit
def residuals(u, ref, uref, sq, dt, res, jac):  # pragma: no cover - compiled
    """Residuals ``res`` (5N) and their Jacobian ``jac`` (5N x 2N) of the plan ``u``
    (2N), rolled out from the origin. ``sq``: square roots of
    ``(q_p, 2 q_theta, r_v, r_omega, terminal)``."""
    n = u.shape[0] // 2
    x = y = th = 0.0
    sens = np.zeros((3, 2 * n))  # d(x, y, theta) / d u so far
    jac[:, :] = 0.0
    for k in range(n):
        v, w = u[2 * k], u[2 * k + 1]
        h = 0.5 * w * dt
        sinc, slope = _sinc_and_slope(h)
        s = v * dt * sinc
        c_, s_ = math.cos(th + h), math.sin(th + h)
        # the columns of earlier inputs go through A = d f / d x (theta only moves x, y)
        for j in range(2 * k):
            sens[0, j] -= s * s_ * sens[2, j]
            sens[1, j] += s * c_ * sens[2, j]
        ds_dw = v * dt * slope * 0.5 * dt
        sens[0, 2 * k] = dt * sinc * c_
        sens[1, 2 * k] = dt * sinc * s_
        sens[2, 2 * k] = 0.0
        sens[0, 2 * k + 1] = ds_dw * c_ - s * s_ * 0.5 * dt
        sens[1, 2 * k + 1] = ds_dw * s_ + s * c_ * 0.5 * dt
        sens[2, 2 * k + 1] = dt
        x += s * c_
        y += s * s_
        th += w * dt
        weight = sq[4] if k == n - 1 else 1.0
        row = 5 * k
        half = 0.5 * (th - ref[3 * k + 2])
        res[row] = sq[0] * weight * (x - ref[3 * k])
        res[row + 1] = sq[0] * weight * (y - ref[3 * k + 1])
        res[row + 2] = sq[1] * weight * math.sin(half)
        res[row + 3] = sq[2] * (v - uref[2 * k])
        res[row + 4] = sq[3] * (w - uref[2 * k + 1])
        d_heading = sq[1] * weight * 0.5 * math.cos(half)
        for j in range(2 * k + 2):
            jac[row, j] = sq[0] * weight * sens[0, j]
            jac[row + 1, j] = sq[0] * weight * sens[1, j]
            jac[row + 2, j] = d_heading * sens[2, j]
        jac[row + 3, 2 * k] = sq[2]
        jac[row + 4, 2 * k + 1] = sq[3]


@fresh_jit
def reference_inputs(e, ff, preview, dt, uref):  # pragma: no cover - compiled
    """``u_ref`` (2N) from the reference poses: the input that carries each pose to the
    next in one period along an arc; the last stage holds the one before."""
    n = uref.shape[0] // 2
    px, py, pt = e[0], e[1], e[2]
    for k in range(n):
        qx, qy, qt = preview[3 * k], preview[3 * k + 1], preview[3 * k + 2]
        turn = math.atan2(math.sin(qt - pt), math.cos(qt - pt))
        sinc, _ = _sinc_and_slope(0.5 * turn)
        chord = math.hypot(qx - px, qy - py)
        mid = pt + 0.5 * turn  # the chord's direction for forward motion
        forward = (qx - px) * math.cos(mid) + (qy - py) * math.sin(mid)
        v = chord / (dt * sinc)
        uref[2 * k] = v if forward >= 0.0 else -v
        uref[2 * k + 1] = turn / dt
        px, py, pt = qx, qy, qt
    if n == 0:
        return
    # a reference at rest (a stop, the end of the reference) gives no chord: take the
    # feedforward's speed there
    if uref[0] == 0.0 and uref[1] == 0.0:
        uref[0], uref[1] = ff[0], ff[1]
