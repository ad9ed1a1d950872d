"""Per-episode tracking metrics and their aggregation."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["METRICS", "CONSTRAINT_RTOL", "at_constraint", "cvar", "episode_metrics", "grid",
           "median_ci"]

#: Metric names, units in brackets.
METRICS = {
    "position_rmse": "m", "heading_rmse": "rad", "max_error": "m", "final_error": "m",
    "convergence_time": "s", "iae": "m s", "itae": "m s^2", "effort": "-",
    "smoothness": "1/s^2", "saturated_fraction": "-", "constraint_steps": "-",
    "solver_failures": "-", "success": "-", "compute_us": "us",
}

#: How close to a limit [share of it] an applied command counts as at the constraint.
CONSTRAINT_RTOL = 1e-4


def at_constraint(command: NDArray[np.float64], saturated: NDArray[np.bool_],
                  limits: tuple[float, float], wheel: tuple[float, float] | None = None
                  ) -> NDArray[np.bool_]:
    """Whether each step's applied command ``(T, 2)`` was at a constraint: changed by
    the limits (``saturated``), or within :data:`CONSTRAINT_RTOL` of the box
    ``(v_max, omega_max)`` or, with ``wheel = (d / 2, r phi_max)``, of the wheel-speed
    diamond (a policy that plans inside the limits, as MPC does, rides them instead
    of being clipped)."""
    u = np.abs(np.asarray(command, dtype=np.float64)).reshape(-1, 2)
    edge = 1.0 - CONSTRAINT_RTOL
    on = (u[:, 0] >= edge * limits[0]) | (u[:, 1] >= edge * limits[1])
    if wheel is not None:
        on |= u[:, 0] + wheel[0] * u[:, 1] >= edge * wheel[1]
    return np.asarray(saturated, dtype=bool).reshape(-1) | on


def cvar(values: Sequence[float], alpha: float = 0.5) -> float:
    """Conditional value at risk: the mean of the worst ``alpha`` share of ``values``
    (the largest; at least one), e.g. the worst half of the episodes' RMSE."""
    x = np.sort(np.asarray(values, dtype=np.float64))[::-1]
    if x.size == 0:
        return float("nan")
    return float(np.mean(x[: max(1, int(np.ceil(alpha * x.size)))]))


def episode_metrics(position_error: NDArray[np.float64], heading_error: NDArray[np.float64],
                    command: NDArray[np.float64], saturated: NDArray[np.bool_],
                    limits: tuple[float, float], dt: float, lost: bool, compute_us: float,
                    tolerance: float = 0.05, wheel: tuple[float, float] | None = None,
                    solver_failures: int = 0) -> dict[str, float]:
    """Metrics of one episode.

    Parameters
    ----------
    position_error : ndarray, shape (T + 1,)
        ``||p_d - p||`` of the tracked point [m], from the start on.
    heading_error : ndarray, shape (T + 1,)
        Wrapped ``e3`` [rad].
    command : ndarray, shape (T, 2)
        Applied ``(v, omega)`` [m/s, rad/s].
    saturated : ndarray of bool, shape (T,)
        Whether the command was clipped or scaled by the limits.
    limits : (v_max, omega_max)
        Normalize the command for effort and smoothness.
    dt : float
        Control period [s].
    lost : bool
        The episode terminated (track lost).
    compute_us : float
        Policy compute time per step and robot [us].
    tolerance : float
        Band [m] for the convergence time: the first time after which the
        error stays below it (``inf`` if never).
    wheel : (d / 2, r phi_max), optional
        The wheel-speed diamond where the env limits the wheels (see
        :func:`at_constraint`, counted in ``constraint_steps``).
    solver_failures : int
        The policy's failed solves in the episode (MPC; 0 for the others).
    """
    e = np.asarray(position_error)
    t = dt * np.arange(e.size)
    inside = e < tolerance
    outside = np.flatnonzero(~inside)
    if not inside[-1] or lost:
        conv = np.inf
    else:
        conv = 0.0 if outside.size == 0 else float(t[outside[-1] + 1])
    u = np.asarray(command) / np.asarray(limits)
    du = np.diff(u, axis=0) / dt if len(u) > 1 else np.zeros((1, 2))
    return {
        "position_rmse": float(np.sqrt(np.mean(e**2))),
        "heading_rmse": float(np.sqrt(np.mean(np.asarray(heading_error) ** 2))),
        "max_error": float(e.max()),
        "final_error": float(e[-1]),
        "convergence_time": conv,
        "iae": float(np.sum(e[1:]) * dt),
        "itae": float(np.sum(t[1:] * e[1:]) * dt),
        "effort": float(np.mean(np.sum(u**2, axis=1))) if len(u) else 0.0,
        "smoothness": float(np.mean(np.sum(du**2, axis=1))),
        "saturated_fraction": float(np.mean(saturated)) if len(saturated) else 0.0,
        "constraint_steps": float(np.count_nonzero(at_constraint(command, saturated, limits,
                                                                 wheel))),
        "solver_failures": float(solver_failures),
        "success": float(not lost),
        "compute_us": float(compute_us),
    }


def median_ci(values: Sequence[float], n_boot: int = 1000, level: float = 0.95,
              seed: int = 0) -> tuple[float, float, float]:
    """Median and a bootstrap confidence interval ``(median, low, high)``."""
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        return (np.nan, np.nan, np.nan)
    rng = np.random.default_rng(seed)
    boots = np.median(x[rng.integers(0, x.size, (n_boot, x.size))], axis=1)
    with np.errstate(invalid="ignore"):  # inf entries (never converged) are fine
        lo, hi = np.quantile(boots, [(1 - level) / 2, (1 + level) / 2], method="nearest")
    return float(np.median(x)), float(lo), float(hi)


def grid(rows: Sequence[Mapping[str, Any]], row_key: str, col_key: str, metric: str,
         labels: Mapping[Any, str] | None = None
         ) -> tuple[dict[tuple[Any, Any], list[float]], list[Any], list[Any], list[str]]:
    """Cells ``(row, col) -> values`` of a tidy results table, the row and column
    keys in first-seen order, and the Markdown header of a table of them (a column
    headed by ``labels[key]`` where given)."""
    cells: dict[tuple[Any, Any], list[float]] = defaultdict(list)
    for r in rows:
        cells[(r[row_key], r[col_key])].append(r[metric])
    rks = list(dict.fromkeys(r[row_key] for r in rows))
    cks = list(dict.fromkeys(r[col_key] for r in rows))
    heads = [str((labels or {}).get(ck, ck)) for ck in cks]
    header = ["| " + row_key + " | " + " | ".join(heads) + " |", "|---" * (len(cks) + 1) + "|"]
    return cells, rks, cks, header
