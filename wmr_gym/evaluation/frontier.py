"""The accuracy-compute frontier: what a robot engineer picks.

Each policy's IQM position RMSE on the standard suite (per conditions preset, seeds
pooled, :mod:`~wmr_gym.evaluation.headline`'s statistic) against its median decision
time, ``compute_us`` of the results: the time of ``predict`` per robot and period,
measured in the run on one core (a batch of episodes amortizes a vectorized policy's
call over its rows; MPC solves row by row).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wmr_gym.evaluation.figures import CONDITIONS_ORDER, policy_colour, save_figure
from wmr_gym.evaluation.harness import policy_group
from wmr_gym.evaluation.statistics import strata, stratified_iqm_ci

__all__ = ["frontier", "frontier_md"]

Rows = Sequence[Mapping[str, Any]]


def frontier(rows: Rows) -> list[dict[str, Any]]:
    """Per policy group of the standard suite's ``rows``: its median ``compute_us`` and
    its IQM position RMSE (with CI) per preset; sorted by decision time."""
    std = [{**r, "policy": policy_group(r["policy"])} for r in rows if r["suite"] == "standard"]
    out = []
    for p in dict.fromkeys(r["policy"] for r in std):
        entry: dict[str, Any] = {"policy": p, "compute_us": float(np.median(
            [r["compute_us"] for r in std if r["policy"] == p]))}
        for c in CONDITIONS_ORDER:
            groups = strata(std, p, "position_rmse", {"conditions": c})
            entry[c] = stratified_iqm_ci(groups) if groups else None
        out.append(entry)
    return sorted(out, key=lambda e: e["compute_us"])


def _figure(entries: Sequence[Mapping[str, Any]], path: Path) -> None:
    import matplotlib.pyplot as plt  # the Agg backend is set by the figures module

    fig, axes = plt.subplots(1, len(CONDITIONS_ORDER), figsize=(11, 3.8), sharex=True)
    for ax, c in zip(axes, CONDITIONS_ORDER, strict=True):
        for e in entries:
            if e[c] is None:
                continue
            iqm, lo, hi = e[c]
            ax.errorbar([e["compute_us"]], [iqm], yerr=[[iqm - lo], [hi - iqm]], fmt="o",
                        ms=5, capsize=2, color=policy_colour(e["policy"]))
            ax.annotate(e["policy"], (e["compute_us"], iqm), fontsize=6,
                        xytext=(3, 2), textcoords="offset points")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(c)
        ax.set_xlabel("median decision time [us]")
        ax.grid(which="both", color="0.93")
    axes[0].set_ylabel("IQM position RMSE [m] (95% CI)")
    save_figure(fig, path)


def frontier_md(folder: Path, rows: Rows) -> list[str]:
    """The report's frontier section: the table and ``frontier.png`` in ``folder``."""
    entries = frontier(rows)
    if not entries:
        return []
    _figure(entries, folder / "frontier.png")
    lines = ["## Accuracy against decision time (standard suite)", "",
             "Each policy's IQM position RMSE [m] (95% stratified bootstrap CI, seeds "
             "pooled) against its median decision time [us]: `predict`'s time per robot "
             "and period in this run, on one core. A batch of 16 episodes amortizes a "
             "vectorized policy's call over its rows; MPC solves each row in turn. "
             "Single-robot times, closed loop, are in `benchmarks/mpc_decision_time.py`. "
             "`nmpc` predicts the ideal unicycle; `nmpc_aware` also the preset's delay and "
             "velocity loop, whose parameters it is given: it knows more than the other "
             "policies (docs/baselines.md). `<run> (ONNX)`: the first seed of each "
             "algorithm, exported to ONNX and run on onnxruntime (one thread), where the "
             "`onnx` extra is installed: its own rows, timed for this table only.",
             "", "| policy | decision [us] | " + " | ".join(CONDITIONS_ORDER) + " |",
             "|---" * (len(CONDITIONS_ORDER) + 2) + "|"]
    for e in entries:
        cells = [("–" if e[c] is None else f"{e[c][0]:.3f} [{e[c][1]:.3f}, {e[c][2]:.3f}]")
                 for c in CONDITIONS_ORDER]
        lines.append(f"| {e['policy']} | {e['compute_us']:.1f} | " + " | ".join(cells) + " |")
    return [*lines, "", "![frontier](frontier.png)", ""]
