"""Aggregate statistics a reviewer expects: interquartile means with stratified
bootstrap confidence intervals, probabilities of improvement, performance
profiles and normalized scores (after Agarwal et al., *Deep RL at the Edge of
the Statistical Precipice*, NeurIPS 2021).

Episodes are grouped in *strata*, one per scenario: the bootstrap resamples
the episodes of every scenario separately (``scipy.stats.bootstrap`` with one
sample per scenario), so each resample keeps the suite's mix of scenarios.
Lower is better for every metric here (position RMSE).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["iqm", "stratified_iqm_ci", "probability_of_improvement", "iqm_difference_ci",
           "performance_profile",
           "normalized_scores", "strata", "BOOTSTRAP_RESAMPLES"]

#: Resamples of every bootstrap (a fixed seed makes the intervals reproducible).
BOOTSTRAP_RESAMPLES = 2000


def iqm(values: ArrayLike, axis: int = -1) -> NDArray[np.float64] | float:
    """Interquartile mean: the mean of the middle 50 % (``scipy.stats.trim_mean``, 25 %)."""
    from scipy.stats import trim_mean

    return trim_mean(np.asarray(values, dtype=np.float64), 0.25, axis=axis)


def strata(rows: Sequence[Mapping[str, Any]], policy: str, metric: str,
           where: Mapping[str, Any] | None = None) -> list[NDArray[np.float64]]:
    """``policy``'s values of ``metric``, one array per scenario (in first-seen
    order), over the rows that match ``where`` (e.g. ``{"conditions": "harsh"}``)."""
    where = dict(where or {})
    groups: dict[str, list[float]] = {}
    for r in rows:
        if r["policy"] == policy and all(r[k] == v for k, v in where.items()):
            groups.setdefault(r["scenario"], []).append(float(r[metric]))
    return [np.asarray(v) for v in groups.values()]


def _bootstrap(samples: Sequence[NDArray[np.float64]], statistic: Any, point: float,
               level: float, seed: int) -> tuple[float, float, float]:
    """``(point, low, high)``: the percentile CI of the vectorized ``statistic`` over
    :data:`BOOTSTRAP_RESAMPLES` stratified resamples of ``samples`` (``scipy.stats.bootstrap``)."""
    from scipy.stats import bootstrap

    res = bootstrap(samples, statistic, n_resamples=BOOTSTRAP_RESAMPLES,
                    confidence_level=level, method="percentile", vectorized=True,
                    random_state=np.random.default_rng(seed))
    return point, float(res.confidence_interval.low), float(res.confidence_interval.high)


def _pooled_iqm(*samples: NDArray[np.float64], axis: int = -1) -> NDArray[np.float64]:
    return iqm(np.concatenate(samples, axis=axis), axis=axis)


def stratified_iqm_ci(groups: Sequence[ArrayLike], level: float = 0.95, seed: int = 0
                      ) -> tuple[float, float, float]:
    """IQM of the pooled values and its stratified bootstrap CI ``(iqm, low, high)``.

    Parameters
    ----------
    groups : sequence of array_like
        One array per stratum (scenario); each needs at least 2 values.
    level : float
        Confidence level.
    seed : int
        Seed of the resampling.
    """
    samples = [np.asarray(g, dtype=np.float64) for g in groups]
    if not samples or any(s.size < 2 for s in samples):
        raise ValueError("groups: need at least one stratum, each with 2 values or more")
    return _bootstrap(samples, _pooled_iqm, float(_pooled_iqm(*samples)), level, seed)


def _improvement(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """``P(X < Y) + P(X = Y) / 2`` over all pairs of the last axes, broadcast over the
    leading ones: the Mann-Whitney ``U`` of ``y`` against ``x`` over ``n_x n_y``."""
    less = (x[..., :, None] < y[..., None, :]).mean(axis=(-2, -1))
    ties = (x[..., :, None] == y[..., None, :]).mean(axis=(-2, -1))
    return less + 0.5 * ties


def probability_of_improvement(x_groups: Sequence[ArrayLike], y_groups: Sequence[ArrayLike],
                               level: float = 0.95, seed: int = 0
                               ) -> tuple[float, float, float]:
    """``P(X < Y)`` (X better: lower values) averaged over the strata, with a
    stratified bootstrap CI ``(p, low, high)``; ties count one half.

    Per stratum it is the Mann-Whitney ``U`` of ``y`` against ``x`` over
    ``n_x n_y`` (``tests/test_statistics.py`` checks it against
    ``scipy.stats.mannwhitneyu``); ``x_groups[k]`` and ``y_groups[k]`` are the
    same scenario.
    """
    xs = [np.asarray(g, dtype=np.float64) for g in x_groups]
    ys = [np.asarray(g, dtype=np.float64) for g in y_groups]
    if len(xs) != len(ys) or not xs or any(a.size < 2 for a in (*xs, *ys)):
        raise ValueError("x_groups, y_groups: need the same strata, each with 2 values or more")
    point = float(np.mean([_improvement(x, y) for x, y in zip(xs, ys, strict=True)]))

    def statistic(*samples: NDArray[np.float64], axis: int = -1) -> NDArray[np.float64]:
        half = len(samples) // 2
        pairs = zip(samples[:half], samples[half:], strict=True)
        return np.mean([_improvement(np.moveaxis(x, axis, -1), np.moveaxis(y, axis, -1))
                        for x, y in pairs], axis=0)

    return _bootstrap([*xs, *ys], statistic, point, level, seed)


def iqm_difference_ci(x_groups: Sequence[ArrayLike], y_groups: Sequence[ArrayLike],
                      level: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """``IQM(x) - IQM(y)`` of the pooled values with a stratified bootstrap CI
    ``(difference, low, high)``: both policies' strata are resampled independently.
    A CI below zero says ``x`` is better (lower) beyond the resampling noise."""
    xs = [np.asarray(g, dtype=np.float64) for g in x_groups]
    ys = [np.asarray(g, dtype=np.float64) for g in y_groups]
    if not xs or not ys or any(a.size < 2 for a in (*xs, *ys)):
        raise ValueError("x_groups, y_groups: need strata with 2 values or more")

    def statistic(*samples: NDArray[np.float64], axis: int = -1) -> NDArray[np.float64]:
        return (_pooled_iqm(*samples[: len(xs)], axis=axis)
                - _pooled_iqm(*samples[len(xs):], axis=axis))

    point = float(statistic(*xs, *ys))
    return _bootstrap([*xs, *ys], statistic, point, level, seed)


def performance_profile(values: ArrayLike, thresholds: ArrayLike) -> NDArray[np.float64]:
    """Fraction of ``values`` at or below each threshold ``(len(thresholds),)``."""
    v = np.sort(np.asarray(values, dtype=np.float64))
    return np.searchsorted(v, np.asarray(thresholds, dtype=np.float64), side="right") / v.size


def normalized_scores(values: ArrayLike, zero: float, hundred: float) -> NDArray[np.float64]:
    """``100 (zero - values) / (zero - hundred)``: 0 at ``zero`` (open loop), 100 at
    ``hundred`` (the best law), above 100 when better than it."""
    if not zero > hundred:
        raise ValueError(f"zero: must exceed hundred (lower is better), got {zero} <= {hundred}")
    return 100.0 * (zero - np.asarray(values, dtype=np.float64)) / (zero - hundred)
