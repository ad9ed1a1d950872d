"""User references: a smooth spline through waypoints or through CSV samples.

The spline is a natural cubic spline in time for each coordinate, so the
reference is twice differentiable and flatness gives ``theta_d, v_d, omega_d``.
Outside its time span the reference holds its end point at rest.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wmr_gym.core.jit import jit
from wmr_gym.references.base import Reference

__all__ = ["SplineReference"]

Arr = NDArray[np.float64]


@jit
def _solve_tridiagonal(lower, diag, upper, rhs):  # pragma: no cover - compiled
    """Solve a tridiagonal system by the Thomas algorithm in O(n) time and memory.

    ``lower[i]``, ``diag[i]``, ``upper[i]`` are the entries of row ``i`` left of,
    on and right of the diagonal (``lower[0]`` and ``upper[-1]`` unused);
    ``rhs`` is ``(n, m)``. Stable without pivoting for the diagonally dominant
    systems of cubic splines.
    """
    n, m = rhs.shape
    c = np.empty(n)
    d = np.empty((n, m))
    c[0] = upper[0] / diag[0]
    for j in range(m):
        d[0, j] = rhs[0, j] / diag[0]
    for i in range(1, n):
        den = diag[i] - lower[i] * c[i - 1]
        c[i] = upper[i] / den if i < n - 1 else 0.0
        for j in range(m):
            d[i, j] = (rhs[i, j] - lower[i] * d[i - 1, j]) / den
    for i in range(n - 2, -1, -1):
        for j in range(m):
            d[i, j] -= c[i] * d[i + 1, j]
    return d


def _natural_second_derivatives(t: Arr, y: Arr) -> Arr:
    """Second derivatives ``(n, m)`` at the knots ``t`` (n,) of the natural cubic
    spline through ``y`` (n, m): the tridiagonal system of the knot conditions,
    solved in O(n) time and memory."""
    n = t.size
    h = np.diff(t)
    lower, diag, upper = np.zeros(n), np.ones(n), np.zeros(n)
    lower[1:-1], diag[1:-1], upper[1:-1] = h[:-1], 2.0 * (h[:-1] + h[1:]), h[1:]
    rhs = np.zeros((n, y.shape[1]))
    slope = np.diff(y, axis=0) / h[:, None]
    rhs[1:-1] = 6.0 * (slope[1:] - slope[:-1])
    return _solve_tridiagonal(lower, diag, upper, rhs)


def dense_second_derivatives(t: Arr, y: Arr) -> Arr:
    """The same knot system written out as the textbook's dense ``n x n`` matrix
    and solved by LU: O(n^2) memory, O(n^3) time. The reference that
    ``tests/test_splines.py`` and ``benchmarks/csv_reference.py`` compare the
    tridiagonal solve with; small ``n`` only."""
    n = t.size
    h = np.diff(t)
    m = np.zeros((n, n))
    rhs = np.zeros((n, y.shape[1]))
    m[0, 0] = m[-1, -1] = 1.0
    for i in range(1, n - 1):
        m[i, i - 1], m[i, i], m[i, i + 1] = h[i - 1], 2 * (h[i - 1] + h[i]), h[i]
        rhs[i] = 6 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1])
    return np.linalg.solve(m, rhs)


class SplineReference(Reference):
    """Natural cubic spline through timed points ``p_d(t_i) = points_i``.

    Parameters
    ----------
    times : array_like, shape (n,)
        Strictly increasing knot times [s], ``n >= 2``; shifted to start at 0.
    points : array_like, shape (n, 2)
        Positions [m].
    reverse : bool
        Drive backwards along the spline.
    """

    persistent = True

    def __init__(self, times: ArrayLike, points: ArrayLike, reverse: bool = False) -> None:
        t = np.asarray(times, dtype=np.float64).ravel()
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] != t.size:
            raise ValueError(f"SplineReference.points: need shape ({t.size}, 2), got {pts.shape}")
        if t.size < 2:
            raise ValueError("SplineReference.times: need at least 2 samples")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(pts))):
            raise ValueError("SplineReference: times and points must be finite")
        bad = np.nonzero(np.diff(t) <= 0)[0]
        if bad.size:
            raise ValueError(f"SplineReference.times: must increase strictly; t[{bad[0] + 1}] = "
                             f"{t[bad[0] + 1]} follows t[{bad[0]}] = {t[bad[0]]}")
        self.knots = t - t[0]
        self.points = pts
        self.second = _natural_second_derivatives(self.knots, pts)
        super().__init__(float(self.knots[-1]), (0.0, 0.0, 0.0), reverse)

    def local_flat_outputs(self, t: Arr) -> tuple[Arr, Arr, Arr]:
        k, y, m2 = self.knots, self.points, self.second
        inside = (t >= 0) & (t <= k[-1])
        tc = np.clip(t, 0.0, k[-1])
        i = np.clip(np.searchsorted(k, tc, side="right") - 1, 0, k.size - 2)
        h = (k[i + 1] - k[i])[:, None]
        a = ((k[i + 1] - tc)[:, None]) / h
        b = 1.0 - a
        p = a * y[i] + b * y[i + 1] + ((a**3 - a) * m2[i] + (b**3 - b) * m2[i + 1]) * h**2 / 6
        dp = (y[i + 1] - y[i]) / h + (-(3 * a**2 - 1) * m2[i] + (3 * b**2 - 1) * m2[i + 1]) * h / 6
        ddp = a * m2[i] + b * m2[i + 1]
        rest = ~inside[:, None]
        return p, np.where(rest, 0.0, dp), np.where(rest, 0.0, ddp)

    @classmethod
    def from_waypoints(cls, waypoints: ArrayLike, speed: float = 0.5, reverse: bool = False
                       ) -> SplineReference:
        """Spline through ``waypoints`` (n, 2) [m], timed by chord length / ``speed`` [m/s]."""
        pts = np.asarray(waypoints, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
            raise ValueError(f"waypoints: need shape (n >= 2, 2), got {pts.shape}")
        if not speed > 0:
            raise ValueError(f"speed: must be > 0 m/s, got {speed!r}")
        chord = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if np.any(chord <= 0):
            i = int(np.argmin(chord))
            raise ValueError(f"waypoints: points {i} and {i + 1} coincide at {pts[i].tolist()}")
        return cls(np.concatenate([[0.0], np.cumsum(chord) / speed]), pts, reverse)

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str], reverse: bool = False) -> SplineReference:
        """Spline through the samples of a CSV file with header ``t, x, y`` [s, m, m]."""
        with open(path, newline="") as fh:
            reader = csv.DictReader(fh)
            names = [n.strip() for n in (reader.fieldnames or [])]
            if not {"t", "x", "y"} <= set(names):
                raise ValueError(f"{path}: need columns 't, x, y', found {names}")
            rows: list[Sequence[float]] = []
            for line, row in enumerate(reader, start=2):
                row = {k.strip(): v for k, v in row.items() if k is not None}
                try:
                    rows.append((float(row["t"]), float(row["x"]), float(row["y"])))
                except (TypeError, ValueError) as exc:
                    raise ValueError(f"{path}:{line}: not a number in {row}") from exc
        data = np.asarray(rows, dtype=np.float64).reshape(-1, 3)
        return cls(data[:, 0], data[:, 1:], reverse)
