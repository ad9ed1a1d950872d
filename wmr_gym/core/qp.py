"""A small dense quadratic program with sparse inequality rows, by a primal-dual
interior-point method (Mehrotra's predictor-corrector), compiled.

The problem::

    minimize    1/2 x' H x + g' x
    subject to  G x <= h

with ``H`` (n x n) symmetric positive definite and each row of ``G`` holding
at most two non-zeros, given as ``index`` (m, 2) and ``coef`` (m, 2) (a row
with one non-zero has ``coef[r, 1] = 0``). That is the shape of a model
predictive controller's condensed QP: box limits, a wheel-speed diamond per
stage and rate limits between stages are each two entries wide, so
``G' D G`` costs ``O(m)`` instead of ``O(m n^2)``.

:func:`solve_qp` is the plain interface; :func:`solve_qp_dense` solves the
same problem with ``G`` as a dense matrix through SciPy, the plain version the
tests check the compiled one against.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from wmr_gym.core.jit import jit

__all__ = ["solve_qp", "solve_qp_dense", "QP_TOLERANCE"]

#: Stopping tolerance of the residuals and the mean complementarity (scaled by
#: ``1 + max |g|`` and ``1 + max |h|``).
QP_TOLERANCE = 1e-10

#: What is accepted when the iteration stalls (the reduced KKT matrix loses its
#: positive definiteness to rounding as the slacks of active rows go to zero).
QP_ACCEPTABLE = 1e-7

_MAX_ITER = 60


@jit
def _cholesky_solve(m, b, n):  # pragma: no cover - compiled
    """Solve ``m x = b`` for a symmetric positive definite ``m`` (overwritten by its factor)."""
    for j in range(n):
        d = m[j, j]
        for k in range(j):
            d -= m[j, k] * m[j, k]
        if d <= 0.0:
            return False
        d = math.sqrt(d)
        m[j, j] = d
        for i in range(j + 1, n):
            s = m[i, j]
            for k in range(j):
                s -= m[i, k] * m[j, k]
            m[i, j] = s / d
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= m[i, k] * b[k]
        b[i] = s / m[i, i]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s -= m[k, i] * b[k]
        b[i] = s / m[i, i]
    return True


@jit
def _g_times(index, coef, x, out):  # pragma: no cover - compiled
    for r in range(index.shape[0]):
        out[r] = coef[r, 0] * x[index[r, 0]] + coef[r, 1] * x[index[r, 1]]


@jit
def _gt_times(index, coef, y, out):  # pragma: no cover - compiled
    out[:] = 0.0
    for r in range(index.shape[0]):
        out[index[r, 0]] += coef[r, 0] * y[r]
        out[index[r, 1]] += coef[r, 1] * y[r]


@jit
def _newton_step(hess, index, coef, s, z, r_d, r_p, r_c, m_work, dx, dz, ds,
                 tmp_m, tmp_n):  # pragma: no cover - compiled
    """One solve of the reduced KKT system ``(H + G' D G) dx = -r_d - G'(D r_p - r_c / s)``,
    ``D = z / s``; then ``dz`` and ``ds``. Returns ``False`` if the matrix is not
    positive definite."""
    n = hess.shape[0]
    m_work[:, :] = hess
    for r in range(index.shape[0]):
        d = z[r] / s[r]
        i0, i1 = index[r, 0], index[r, 1]
        c0, c1 = coef[r, 0], coef[r, 1]
        m_work[i0, i0] += d * c0 * c0
        m_work[i1, i1] += d * c1 * c1
        m_work[i0, i1] += d * c0 * c1
        m_work[i1, i0] += d * c0 * c1
        tmp_m[r] = d * r_p[r] - r_c[r] / s[r]
    _gt_times(index, coef, tmp_m, tmp_n)
    for i in range(n):
        dx[i] = -r_d[i] - tmp_n[i]
    if not _cholesky_solve(m_work, dx, n):
        return False
    _g_times(index, coef, dx, tmp_m)
    for r in range(index.shape[0]):
        dz[r] = z[r] / s[r] * (tmp_m[r] + r_p[r]) - r_c[r] / s[r]
        ds[r] = -(r_c[r] + s[r] * dz[r]) / z[r]
    return True


@jit
def _max_step(v, dv):  # pragma: no cover - compiled
    alpha = 1.0
    for r in range(v.shape[0]):
        if dv[r] < 0.0:
            alpha = min(alpha, -v[r] / dv[r])
    return alpha


@jit
def _solve_qp(hess, grad, index, coef, bound, x):  # pragma: no cover - compiled
    """The compiled solver: ``x`` is the start on entry and the solution on return;
    returns the iterations used (``-1``: not converged)."""
    n, m = hess.shape[0], index.shape[0]
    s, z = np.empty(m), np.empty(m)
    r_d, r_p, r_c = np.empty(n), np.empty(m), np.empty(m)
    dx, dz, ds = np.empty(n), np.empty(m), np.empty(m)
    dx_a, dz_a, ds_a = np.empty(n), np.empty(m), np.empty(m)
    m_work, tmp_m, tmp_n = np.empty((n, n)), np.empty(m), np.empty(n)
    _g_times(index, coef, x, tmp_m)
    for r in range(m):
        s[r] = max(bound[r] - tmp_m[r], 1e-2)
        z[r] = 1.0
    scale_g = 1.0 + np.max(np.abs(grad))
    scale_h = 1.0 + np.max(np.abs(bound))
    acceptable = False
    for it in range(_MAX_ITER):
        _gt_times(index, coef, z, tmp_n)
        for i in range(n):
            acc = grad[i] + tmp_n[i]
            for j in range(n):
                acc += hess[i, j] * x[j]
            r_d[i] = acc
        _g_times(index, coef, x, tmp_m)
        mu = 0.0
        for r in range(m):
            r_p[r] = tmp_m[r] + s[r] - bound[r]
            mu += s[r] * z[r]
        mu /= m
        worst_d, worst_p = np.max(np.abs(r_d)) / scale_g, np.max(np.abs(r_p)) / scale_h
        if worst_d <= QP_TOLERANCE and worst_p <= QP_TOLERANCE and mu <= QP_TOLERANCE * scale_h:
            return it
        acceptable = (worst_d <= QP_ACCEPTABLE and worst_p <= QP_ACCEPTABLE
                      and mu <= QP_ACCEPTABLE * scale_h)
        if acceptable and mu <= 1e-4 * QP_TOLERANCE * scale_h:
            return it  # complementary to rounding: further steps only amplify rounding
        for r in range(m):  # the predictor (affine) step
            r_c[r] = s[r] * z[r]
        if not _newton_step(hess, index, coef, s, z, r_d, r_p, r_c, m_work, dx_a, dz_a,
                            ds_a, tmp_m, tmp_n):
            return it if acceptable else -1
        alpha = min(_max_step(s, ds_a), _max_step(z, dz_a))
        mu_aff = 0.0
        for r in range(m):
            mu_aff += (s[r] + alpha * ds_a[r]) * (z[r] + alpha * dz_a[r])
        sigma = (mu_aff / m / mu) ** 3
        for r in range(m):  # the corrector, centred by sigma
            r_c[r] = s[r] * z[r] + ds_a[r] * dz_a[r] - sigma * mu
        if not _newton_step(hess, index, coef, s, z, r_d, r_p, r_c, m_work, dx, dz, ds,
                            tmp_m, tmp_n):
            return it if acceptable else -1
        alpha = min(1.0, 0.995 * min(_max_step(s, ds), _max_step(z, dz)))
        for i in range(n):
            x[i] += alpha * dx[i]
        for r in range(m):
            s[r] += alpha * ds[r]
            z[r] += alpha * dz[r]
    return _MAX_ITER if acceptable else -1


def solve_qp(hess: NDArray[np.float64], grad: NDArray[np.float64],
             index: NDArray[np.int64], coef: NDArray[np.float64],
             bound: NDArray[np.float64], start: NDArray[np.float64] | None = None
             ) -> tuple[NDArray[np.float64], int]:
    """Minimize ``1/2 x' H x + g' x`` subject to ``G x <= h`` (see the module docstring).

    Parameters
    ----------
    hess : ndarray, shape (n, n)
        Symmetric positive definite ``H``.
    grad : ndarray, shape (n,)
        ``g``.
    index, coef : ndarray, shape (m, 2)
        The columns and values of each row's (at most two) non-zeros of ``G``.
    bound : ndarray, shape (m,)
        ``h``.
    start : ndarray, shape (n,), optional
        Where the iteration starts (a warm start; default zeros).

    Returns
    -------
    x : ndarray, shape (n,)
        The minimizer.
    iterations : int
        Interior-point iterations used; ``-1`` if the solver did not converge
        in 60 (an infeasible problem, or ``H`` not positive definite). Where
        rounding stalls the iteration, residuals within :data:`QP_ACCEPTABLE`
        are accepted.
    """
    x = np.zeros(len(grad)) if start is None else np.array(start, dtype=np.float64)
    iterations = _solve_qp(np.ascontiguousarray(hess, np.float64),
                           np.ascontiguousarray(grad, np.float64),
                           np.ascontiguousarray(index, np.int64),
                           np.ascontiguousarray(coef, np.float64),
                           np.ascontiguousarray(bound, np.float64), x)
    return x, int(iterations)


def solve_qp_dense(hess: NDArray[np.float64], grad: NDArray[np.float64],
                   g_matrix: NDArray[np.float64], bound: NDArray[np.float64]
                   ) -> NDArray[np.float64]:
    """The same problem with a dense ``G`` by SciPy's trust-region solver: the plain
    version :func:`solve_qp` is tested against (slow; for tests)."""
    from scipy.optimize import LinearConstraint, minimize

    res = minimize(lambda x: 0.5 * x @ hess @ x + grad @ x, np.zeros(len(grad)),
                   jac=lambda x: hess @ x + grad, hess=lambda x: hess, method="trust-constr",
                   constraints=[LinearConstraint(g_matrix, -np.inf, bound)],
                   options={"gtol": 1e-12, "xtol": 1e-14, "maxiter": 5000})
    return res.x
