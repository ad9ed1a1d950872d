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

__all__ = ["reference_inputs", "residuals", "change_residuals", "aware_residuals",
           "advance_actuators", "normal_equations"]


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
def _stage_residuals(k, n, x, y, th, u, ref, uref, sq, res):  # pragma: no cover - compiled
    """Stage ``k``'s five residuals (of ``n``) for the predicted pose ``(x, y, th)``:
    position, heading (``sin`` of half the gap) and the input's gap to ``u_ref``;
    the last stage's pose rows weighted by ``sq[4]``. Returns that weight."""
    weight = sq[4] if k == n - 1 else 1.0
    row = 5 * k
    res[row] = sq[0] * weight * (x - ref[3 * k])
    res[row + 1] = sq[0] * weight * (y - ref[3 * k + 1])
    res[row + 2] = sq[1] * weight * math.sin(0.5 * (th - ref[3 * k + 2]))
    res[row + 3] = sq[2] * (u[2 * k] - uref[2 * k])
    res[row + 4] = sq[3] * (u[2 * k + 1] - uref[2 * k + 1])
    return weight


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
        weight = _stage_residuals(k, n, x, y, th, u, ref, uref, sq, res)
        row = 5 * k
        d_heading = sq[1] * weight * 0.5 * math.cos(0.5 * (th - ref[3 * k + 2]))
        for j in range(2 * k + 2):
            jac[row, j] = sq[0] * weight * sens[0, j]
            jac[row + 1, j] = sq[0] * weight * sens[1, j]
            jac[row + 2, j] = d_heading * sens[2, j]
        jac[row + 3, 2 * k] = sq[2]
        jac[row + 4, 2 * k + 1] = sq[3]


@fresh_jit
def change_residuals(u, last, weights, res, jac):  # pragma: no cover - compiled
    """The input changes ``weights[j] (u_k,j - u_k-1,j)`` (2N rows; ``u_{-1} = last``,
    the input sent last; ``j``: v, omega) and their constant Jacobian, for a plan
    ``u`` (2N)."""
    jac[:, :] = 0.0
    for a in range(u.shape[0]):
        before = last[a] if a < 2 else u[a - 2]
        weight = weights[a % 2]
        res[a] = weight * (u[a] - before)
        jac[a, a] = weight
        if a >= 2:
            jac[a, a - 2] = -weight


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


@fresh_jit
def _aware_rollout(u, queue, depth, loop, n_sub, alpha, dv, dw, dt, ref, uref, sq,
                   res):  # pragma: no cover - compiled
    """:func:`residuals` of the actuator-aware model, residuals only: the commands of
    the first ``depth`` periods are the ``queue`` already sent (the delay line), and
    each of ``n_sub`` substeps moves the velocity loop ``loop`` towards the released
    command by ``alpha`` of the gap, at most ``(dv, dw)``, as the env's loop does."""
    n = u.shape[0] // 2
    h = dt / n_sub
    x = y = th = 0.0
    lv, lw = loop[0], loop[1]
    for k in range(n):
        if k < depth:
            cv, cw = queue[k, 0], queue[k, 1]
        else:
            cv, cw = u[2 * (k - depth)], u[2 * (k - depth) + 1]
        for _ in range(n_sub):
            lv += min(dv, max(-dv, alpha * (cv - lv)))
            lw += min(dw, max(-dw, alpha * (cw - lw)))
            half = 0.5 * lw * h
            sinc, _ = _sinc_and_slope(half)
            s = lv * h * sinc
            x += s * math.cos(th + half)
            y += s * math.sin(th + half)
            th += lw * h
        _stage_residuals(k, n, x, y, th, u, ref, uref, sq, res)


@fresh_jit
def aware_residuals(u, queue, depth, loop, n_sub, alpha, dv, dw, dt, ref, uref, sq, res,
                    jac):  # pragma: no cover - compiled
    """Residuals ``res`` and Jacobian ``jac`` of the actuator-aware model
    (:func:`_aware_rollout`); the Jacobian by central differences (the loop's
    acceleration clip has kinks that a closed form would have to branch on)."""
    _aware_rollout(u, queue, depth, loop, n_sub, alpha, dv, dw, dt, ref, uref, sq, res)
    up, down = np.empty(res.shape[0]), np.empty(res.shape[0])
    for j in range(u.shape[0]):
        step = 1e-6 * (1.0 + abs(u[j]))
        keep = u[j]
        u[j] = keep + step
        _aware_rollout(u, queue, depth, loop, n_sub, alpha, dv, dw, dt, ref, uref, sq, up)
        u[j] = keep - step
        _aware_rollout(u, queue, depth, loop, n_sub, alpha, dv, dw, dt, ref, uref, sq, down)
        u[j] = keep
        for r in range(res.shape[0]):
            jac[r, j] = (up[r] - down[r]) / (2.0 * step)


@fresh_jit
def advance_actuators(command, queue, depth, loop, n_sub, alpha, dv, dw
                      ):  # pragma: no cover - compiled
    """After a decision: one period of the delay line and velocity loop, as the env
    runs them, from the command just sent (the controller's own estimate; exact
    without slip and noise, which act after the loop)."""
    if depth > 0:
        cv, cw = queue[0, 0], queue[0, 1]
        for q in range(depth - 1):
            queue[q, 0], queue[q, 1] = queue[q + 1, 0], queue[q + 1, 1]
        queue[depth - 1, 0], queue[depth - 1, 1] = command[0], command[1]
    else:
        cv, cw = command[0], command[1]
    for _ in range(n_sub):
        loop[0] += min(dv, max(-dv, alpha * (cv - loop[0])))
        loop[1] += min(dw, max(-dw, alpha * (cw - loop[1])))


@fresh_jit
def normal_equations(jac, res, hess, grad):  # pragma: no cover - compiled
    """The Gauss-Newton step's ``hess = J' J`` and ``grad = J' r``. ``J`` is zero
    above each input's stage (5 rows a stage, 2 inputs), so each column's sums
    start at its stage's first row."""
    for a in range(jac.shape[1]):
        first = 5 * (a // 2)
        acc = 0.0
        for r in range(first, jac.shape[0]):
            acc += jac[r, a] * res[r]
        grad[a] = acc
        for b in range(a + 1):
            acc = 0.0
            for r in range(first, jac.shape[0]):
                acc += jac[r, a] * jac[r, b]
            hess[a, b] = acc
            hess[b, a] = acc
