"""How fast a training run beats the laws: the bookkeeping of ``wmr-gym train``.

Before training starts, :func:`law_reference` runs every tracking law (default
and tuned gains, MPC excluded) on the run's own held-out selection scenarios,
with the evaluation's seeds, and keeps per conditions preset the best law and
its IQM of the position RMSE. Each held-out evaluation of training records
its wall time and its IQM per preset (:func:`preset_iqms`); at the end,
:func:`time_to_targets` reads the history for

- **time to beat**: the first evaluation whose IQM under a preset is below the
  best law's there (harsh is the headline's);
- **time to near best**: the first evaluation whose selection score is within
  ``tolerance`` (5 %) of the best score of the run (or of a given reference,
  e.g. a long run's).

Both are given in training seconds (wall time less the time spent in the
evaluations themselves) and in wall seconds since training started.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from wmr_gym.controllers import BASELINES
from wmr_gym.evaluation.harness import baseline_factories, is_reference_law
from wmr_gym.evaluation.runner import run_batch
from wmr_gym.evaluation.statistics import iqm

__all__ = ["law_reference", "preset_iqms", "time_to_targets"]


def preset_iqms(scenarios: Sequence[Any], metrics: Sequence[Sequence[Mapping[str, float]]],
                metric: str = "position_rmse") -> dict[str, float]:
    """The IQM of ``metric`` over the episodes of each conditions preset of the
    tracking ``scenarios`` (one list of episode metrics per scenario)."""
    values: dict[str, list[float]] = {}
    for sc, ms in zip(scenarios, metrics, strict=True):
        values.setdefault(str(sc.conditions), []).extend(m[metric] for m in ms)
    return {cond: float(iqm(v)) for cond, v in values.items()}


def law_reference(scenarios: Sequence[Any], seed: int = 10_000) -> dict[str, dict[str, Any]]:
    """Per conditions preset of the tracking ``scenarios``: the law (default or tuned
    gains, open loop and MPC excluded) with the lowest IQM of the position RMSE on
    them, run with the evaluation's ``seed``; ``{preset: {"policy", "iqm"}}``."""
    names = [n for n in BASELINES if is_reference_law(n)]
    factories = {**baseline_factories(names), **baseline_factories(names, tuned=True)}
    best: dict[str, dict[str, Any]] = {}
    for name, factory in factories.items():
        metrics = [run_batch(factory, sc, seed=seed)[0] for sc in scenarios]
        for cond, value in preset_iqms(scenarios, metrics).items():
            if cond not in best or value < best[cond]["iqm"]:
                best[cond] = {"policy": name, "iqm": value}
    return best


def _first(history: Sequence[Mapping[str, Any]], test: Any) -> dict[str, Any] | None:
    """When the first row that passes ``test`` was evaluated (``None``: never)."""
    for row in history:
        if test(row):
            return {"train_seconds": row["train_seconds"], "wall_seconds": row["wall_seconds"],
                    "timesteps": int(row["timesteps"])}
    return None


def time_to_targets(history: Sequence[Mapping[str, Any]],
                    reference: Mapping[str, Mapping[str, Any]],
                    best_score: float | None = None, tolerance: float = 0.05
                    ) -> dict[str, Any]:
    """The times to beat the best law per preset and to come near the best score.

    Parameters
    ----------
    history : sequence of dict
        The run's evaluations in order: ``timesteps``, ``train_seconds``,
        ``wall_seconds``, ``score`` and ``iqm_<preset>``.
    reference : mapping
        :func:`law_reference`'s ``{preset: {"policy", "iqm"}}``.
    best_score : float, optional
        The score to come near (lower is better); default: the run's best.
    tolerance : float
        How near: ``score <= (1 + tolerance) * best_score``.

    Returns
    -------
    dict
        ``beat_<preset>``: ``{"train_seconds", "wall_seconds", "timesteps"}`` of the
        first evaluation below the law, or ``None``; ``near_best``: the same for
        the score; ``best_score`` and ``tolerance``.
    """
    if not 0 <= tolerance < 1:
        raise ValueError(f"tolerance: must be in [0, 1), got {tolerance!r}")
    scores = [float(r["score"]) for r in history]
    best = float(best_score) if best_score is not None else min(scores, default=np.nan)
    out: dict[str, Any] = {}
    for cond, law in reference.items():
        key = f"iqm_{cond}"
        out[f"beat_{cond}"] = _first(history, lambda r, k=key, v=law["iqm"]: k in r
                                     and float(r[k]) < v)
    out["near_best"] = (None if not np.isfinite(best) else
                        _first(history, lambda r: float(r["score"]) <= (1 + tolerance) * best))
    out.update(best_score=best, tolerance=tolerance)
    return out
