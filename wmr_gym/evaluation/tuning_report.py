"""Did the laws' gain tuning converge? The report's section on the committed sweeps.

Each committed trials table (``baselines/tuning/*.csv``, written by ``wmr-gym sweep
gains``: one row per trial with ``conditions``, ``law``, ``trial``, the gains,
``objective`` [m] and ``seconds``) is one sweep. Per law and preset,
:func:`convergence` gives the best-so-far objective at half of the trials and at
the end; a search has **converged** when the last half improved the best by at most
:data:`CONVERGED_RTOL` (1 %). :func:`fig_convergence` plots the best-so-far
objective against the trial, one panel per preset.
"""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wmr_gym.controllers.gains import objective_unit
from wmr_gym.evaluation.figures import CONDITIONS_ORDER, policy_colour, save_figure

__all__ = ["CONVERGED_RTOL", "convergence", "convergence_md", "fig_convergence", "of_unit",
           "read_trials"]

#: The largest relative improvement of the best objective over the last half of the
#: trials for which a search counts as converged.
CONVERGED_RTOL = 0.01


def read_trials(path: str | Path) -> list[dict[str, Any]]:
    """A sweep's trials table: ``law``, ``conditions``, ``trial`` (int), ``objective``
    and ``seconds`` (float) of each row, in trial order per law and preset."""
    path = Path(path)
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    try:
        out = [{"law": r["law"], "conditions": r["conditions"], "trial": int(r["trial"]),
                "objective": float(r["objective"]), "seconds": float(r["seconds"])}
               for r in rows]
    except (KeyError, ValueError) as exc:
        raise ValueError(f"{path}: not a trials table of wmr-gym sweep gains ({exc})") from None
    return sorted(out, key=lambda r: (r["law"], r["conditions"], r["trial"]))


def _best_so_far(rows: Sequence[Mapping[str, Any]], law: str, cond: str) -> np.ndarray:
    values = [r["objective"] for r in rows if r["law"] == law and r["conditions"] == cond]
    return np.minimum.accumulate(np.asarray(values, dtype=np.float64))


def convergence(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per law and preset of a sweep's ``rows``: ``trials``, ``compute_s`` (the trials'
    own seconds, on one core each), ``best_half`` and ``best`` (in the objective's unit),
    ``last_half_gain`` (the relative improvement of the best over the last half) and
    ``converged``."""
    out = []
    for law, cond in dict.fromkeys((r["law"], r["conditions"]) for r in rows):
        best = _best_so_far(rows, law, cond)
        half = float(best[max(0, len(best) // 2 - 1)])
        gain = (half - float(best[-1])) / half if half > 0 else 0.0
        seconds = sum(r["seconds"] for r in rows if r["law"] == law and r["conditions"] == cond)
        out.append({"law": law, "conditions": cond, "trials": len(best),
                    "compute_s": float(seconds), "best_half": half, "best": float(best[-1]),
                    "last_half_gain": gain, "converged": gain <= CONVERGED_RTOL})
    return out


def convergence_md(sweeps: Mapping[str, Sequence[Mapping[str, Any]]]) -> list[str]:
    """The table of every sweep (by its file's name) as Markdown lines; the objectives
    in their law's unit (:func:`~wmr_gym.controllers.gains.objective_unit`)."""
    lines = ["| sweep | law | preset | trials | compute [s] | best at half | best | "
             "last half's gain | converged |", "|---|---|---|---|---|---|---|---|---|"]
    for name, rows in sweeps.items():
        for c in convergence(rows):
            unit = objective_unit(c["law"])
            lines.append(f"| {name} | {c['law']} | {c['conditions']} | {c['trials']} | "
                         f"{c['compute_s']:.0f} | {c['best_half']:.4g} {unit} | "
                         f"{c['best']:.4g} {unit} | {100 * c['last_half_gain']:.1f} % | "
                         f"{'yes' if c['converged'] else '**no**'} |")
    return lines


def of_unit(sweeps: Mapping[str, Sequence[Mapping[str, Any]]], unit: str
            ) -> dict[str, list[Mapping[str, Any]]]:
    """The rows of each sweep whose law's objective is in ``unit`` (sweeps without any
    left out)."""
    kept = {name: [r for r in rows if objective_unit(r["law"]) == unit]
            for name, rows in sweeps.items()}
    return {name: rows for name, rows in kept.items() if rows}


def fig_convergence(sweeps: Mapping[str, Sequence[Mapping[str, Any]]], path: Path,
                    unit: str = "m") -> None:
    """Best-so-far objective (in ``unit``) against the trial (log axis), a panel per
    preset, a line per law and sweep (the sweeps told apart by line style)."""
    import matplotlib.pyplot as plt

    presets = [c for c in CONDITIONS_ORDER
               if any(r["conditions"] == c for rows in sweeps.values() for r in rows)]
    fig, axes = plt.subplots(1, max(1, len(presets)), figsize=(4.2 * max(1, len(presets)), 3.4),
                             squeeze=False)
    styles = ("-", "--", ":", "-.")
    for ax, cond in zip(axes[0], presets, strict=False):
        for k, (name, rows) in enumerate(sweeps.items()):
            for law in dict.fromkeys(r["law"] for r in rows if r["conditions"] == cond):
                best = _best_so_far(rows, law, cond)
                ax.plot(np.arange(1, len(best) + 1), best, styles[k % len(styles)],
                        color=policy_colour(law), label=f"{law} ({name})")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(cond)
        ax.set_xlabel("trial")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel(f"best objective so far [{unit}]")
    legend: dict[str, Any] = {}
    for ax in axes[0]:  # every sweep's lines, whichever panel holds them
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            legend.setdefault(label, handle)
    handles, labels = list(legend.values()), list(legend)
    fig.legend(handles, labels, loc="lower center", ncol=min(4, max(1, len(labels))),
               fontsize=7, bbox_to_anchor=(0.5, -0.02))
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    save_figure(fig, path)
