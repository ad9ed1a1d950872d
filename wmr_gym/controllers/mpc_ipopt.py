"""The full nonlinear program of :class:`~wmr_gym.controllers.mpc.NMPCTracker`
solved by IPOPT through CasADi: the accuracy reference of the real-time path.

Multiple shooting: the states ``x_1 .. x_N`` and inputs ``u_0 .. u_{N-1}`` are
the variables, the dynamics gaps equality constraints; warm start from the
previous solution shifted by one period. The model, cost and constraints are
those of :mod:`wmr_gym.controllers.mpc`. Needs the ``mpc`` extra (CasADi).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from wmr_gym.controllers.mpc_model import reference_inputs

__all__ = ["IpoptSolver"]


def _casadi() -> Any:
    try:
        import casadi
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError("NMPCTracker(solver='ipopt') needs CasADi "
                          "(pip install 'wmr-gym[mpc]')") from exc
    return casadi


def _sinc(ca: Any, h: Any) -> Any:
    """``sin(h) / h``, smooth through 0: its series (exact to rounding) for
    ``|h| <= 0.25``, else the quotient (whose divisor is kept off 0 there)."""
    q = h * h
    series = 1 + q * (-1 / 6 + q * (1 / 120 + q * (-1 / 5040 + q * (1 / 362880 + q * (
        -1 / 39916800 + q / 6227020800)))))
    small = ca.fabs(h) <= 0.25
    return ca.if_else(small, series, ca.sin(h) / (h + small))


class IpoptSolver:
    """One IPOPT program per tracker, called row by row with numbers."""

    def __init__(self, tracker: Any) -> None:
        ca = _casadi()
        n, dt = tracker.horizon, tracker.dt
        xs = ca.SX.sym("x", 3, n)
        us = ca.SX.sym("u", 2, n)
        ref = ca.SX.sym("ref", 3, n)
        uref = ca.SX.sym("uref", 2, n)
        last = ca.SX.sym("last", 2)
        cost, gaps = 0, []
        x = ca.SX.zeros(3)
        for k in range(n):
            v, w = us[0, k], us[1, k]
            h = 0.5 * w * dt
            s = v * dt * _sinc(ca, h)
            nxt = ca.vertcat(x[0] + s * ca.cos(x[2] + h), x[1] + s * ca.sin(x[2] + h),
                             x[2] + w * dt)
            gaps.append(xs[:, k] - nxt)
            x = xs[:, k]
            weight = tracker.terminal if k == n - 1 else 1.0
            cost += weight * (tracker.q_p * ((x[0] - ref[0, k]) ** 2 + (x[1] - ref[1, k]) ** 2)
                              + tracker.q_theta * (1 - ca.cos(x[2] - ref[2, k])))
            cost += tracker.r_v * (v - uref[0, k]) ** 2 + tracker.r_omega * (w - uref[1, k]) ** 2
        u_flat = ca.reshape(us, 2 * n, 1)
        rows = []
        for r in range(len(tracker._index)):
            (i0, i1), (c0, c1) = tracker._index[r], tracker._coef[r]
            expr = c0 * u_flat[int(i0)] + c1 * u_flat[int(i1)]
            if r < tracker._rate_rows:
                expr -= c0 * last[r // 2]
            rows.append(expr)
        g = ca.vertcat(*gaps, *rows)
        self.n_gap = 3 * n
        self.upper = np.concatenate([np.zeros(3 * n), tracker._bound])
        self.lower = np.concatenate([np.zeros(3 * n), np.full(len(rows), -np.inf)])
        w_vars = ca.vertcat(ca.reshape(xs, 3 * n, 1), u_flat)
        params = ca.vertcat(ca.reshape(ref, 3 * n, 1), ca.reshape(uref, 2 * n, 1), last)
        self.solver = ca.nlpsol("nmpc", "ipopt", {"x": w_vars, "p": params, "f": cost, "g": g},
                                {"expand": True, "print_time": False,
                                 "ipopt": {"print_level": 0, "tol": 1e-10,
                                           "acceptable_tol": 1e-8, "sb": "yes"}})
        limits = np.tile(tracker._limits, n)
        self.lbx = np.concatenate([np.full(3 * n, -np.inf), -limits])
        self.ubx = np.concatenate([np.full(3 * n, np.inf), limits])
        self.tracker = tracker
        self._w = np.zeros((0, 5 * n))

    def decide(self, rows: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        """One decision per observation row; ``out`` gets the first inputs."""
        t, n = self.tracker, self.tracker.horizon
        if self._w.shape[0] != rows.shape[0]:
            self._w = np.zeros((rows.shape[0], 5 * n))
        lay = t.layout
        uref = np.empty(2 * n)
        for i, row in enumerate(rows):
            e, ff = row[lay.error], row[lay.feedforward]
            ref = np.ascontiguousarray(row[lay.preview.start:lay.preview.start + 3 * n])
            reference_inputs(e, ff, ref, t.dt, uref)
            if not t._started[i]:
                t._last[i] = np.clip(uref[:2], -t._limits, t._limits)
                self._w[i, :3 * n] = ref  # states on the reference, inputs its own
                self._w[i, 3 * n:] = np.clip(uref, -np.tile(t._limits, n),
                                             np.tile(t._limits, n))
                t._started[i] = True
            else:  # shifted by one period
                w = self._w[i]
                w[:3 * n - 3], w[3 * n:5 * n - 2] = w[3:3 * n].copy(), w[3 * n + 2:].copy()
            sol = self.solver(x0=self._w[i], p=np.concatenate([ref, uref, t._last[i]]),
                              lbx=self.lbx, ubx=self.ubx, lbg=self.lower, ubg=self.upper)
            if self.solver.stats()["success"]:
                self._w[i] = np.asarray(sol["x"]).ravel()
            else:
                t.failures[i] += 1
            u0 = np.clip(self._w[i, 3 * n:3 * n + 2], -t._limits, t._limits)
            t._plans[i] = self._w[i, 3 * n:]
            out[i] = u0
            t._last[i] = u0
