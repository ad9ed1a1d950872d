"""Did the laws' gain tuning converge? The report's section on the committed sweeps.

Each committed trials table (``baselines/tuning/*.csv``, written by ``wmr-gym sweep
gains``: one row per trial with ``conditions``, ``law``, ``trial``, the gains,
``objective`` [m] and ``seconds``) is one sweep. Per law and preset,
:func:`convergence` gives the best-so-far objective at half of the trials and at
the end; a search has **converged** when the last half improved the best by at most
:data:`CONVERGED_RTOL` (1 %), and its gains are **in use** when its best trial's are
the committed ones (a later sweep may have replaced them, or continued the search:
``wmr-gym sweep gains --continue-from``). :func:`fig_convergence` plots the
best-so-far objective of the searches in use against the trial, one panel per preset.
"""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wmr_gym.controllers.gains import objective_unit
from wmr_gym.evaluation.figures import CONDITIONS_ORDER, policy_colour, save_figure

__all__ = ["CONVERGED_RTOL", "convergence", "convergence_md", "fig_convergence",
           "in_use_summary", "of_unit", "read_trials", "searches_in_use"]

#: The columns of a trials table that are not gains.
_NOT_GAINS = ("law", "conditions", "trial", "objective", "seconds")

#: The largest relative improvement of the best objective over the last half of the
#: trials for which a search counts as converged.
CONVERGED_RTOL = 0.01


def read_trials(path: str | Path) -> list[dict[str, Any]]:
    """A sweep's trials table: ``law``, ``conditions``, ``trial`` (int), ``objective``
    and ``seconds`` (float) and the ``gains`` (a dict of floats: the row's filled
    columns but these) of each row, in trial order per law and preset."""
    path = Path(path)
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    try:
        out = [{"law": r["law"], "conditions": r["conditions"], "trial": int(r["trial"]),
                "objective": float(r["objective"]), "seconds": float(r["seconds"]),
                "gains": {k: float(v) for k, v in r.items() if k not in _NOT_GAINS and v}}
               for r in rows]
    except (KeyError, ValueError) as exc:
        raise ValueError(f"{path}: not a trials table of wmr-gym sweep gains ({exc})") from None
    return sorted(out, key=lambda r: (r["law"], r["conditions"], r["trial"]))


def _best_so_far(rows: Sequence[Mapping[str, Any]], law: str, cond: str) -> np.ndarray:
    values = [r["objective"] for r in rows if r["law"] == law and r["conditions"] == cond]
    return np.minimum.accumulate(np.asarray(values, dtype=np.float64))


def convergence(rows: Sequence[Mapping[str, Any]],
                committed: Mapping[str, Mapping[str, Mapping[str, float]]] | None = None
                ) -> list[dict[str, Any]]:
    """Per law and preset of a sweep's ``rows``: ``trials``, ``compute_s`` (the trials'
    own seconds, on one core each), ``best_half`` and ``best`` (in the objective's unit),
    ``last_half_gain`` (the relative improvement of the best over the last half),
    ``converged`` and, given the ``committed`` gains (a gains file's ``gains``: preset,
    law, gains), ``in_use``: whether the first best trial's gains are the committed
    ones (else None)."""
    out = []
    for law, cond in dict.fromkeys((r["law"], r["conditions"]) for r in rows):
        mine = [r for r in rows if r["law"] == law and r["conditions"] == cond]
        best = _best_so_far(mine, law, cond)
        half = float(best[max(0, len(best) // 2 - 1)])
        gain = (half - float(best[-1])) / half if half > 0 else 0.0
        first_best = min(mine, key=lambda r: r["objective"])
        in_use = (None if committed is None else
                  first_best.get("gains") == committed.get(cond, {}).get(law))
        out.append({"law": law, "conditions": cond, "trials": len(best),
                    "compute_s": float(sum(r["seconds"] for r in mine)), "best_half": half,
                    "best": float(best[-1]), "last_half_gain": gain,
                    "converged": gain <= CONVERGED_RTOL, "in_use": in_use})
    return out


def convergence_md(sweeps: Mapping[str, Sequence[Mapping[str, Any]]],
                   committed: Mapping[str, Mapping[str, Mapping[str, float]]] | None = None
                   ) -> list[str]:
    """The table of every sweep (by its file's name) as Markdown lines; the objectives
    in their law's unit (:func:`~wmr_gym.controllers.gains.objective_unit`); given the
    ``committed`` gains, a column says whether each search's are in use."""
    use = committed is not None
    lines = ["| sweep | law | preset | trials | compute [s] | best at half | best | "
             "last half's gain | converged |" + (" gains in use |" if use else ""),
             "|---|---|---|---|---|---|---|---|---|" + ("---|" if use else "")]
    for name, rows in sweeps.items():
        for c in convergence(rows, committed):
            unit = objective_unit(c["law"])
            lines.append(f"| {name} | {c['law']} | {c['conditions']} | {c['trials']} | "
                         f"{c['compute_s']:.0f} | {c['best_half']:.4g} {unit} | "
                         f"{c['best']:.4g} {unit} | {100 * c['last_half_gain']:.1f} % | "
                         f"{'yes' if c['converged'] else '**no**'} |"
                         + ((" yes |" if c["in_use"] else " – |") if use else ""))
    return lines


def searches_in_use(sweeps: Mapping[str, Sequence[Mapping[str, Any]]],
                    committed: Mapping[str, Mapping[str, Mapping[str, float]]]
                    ) -> dict[tuple[str, str], tuple[str, dict[str, Any]]]:
    """Per (law, preset): the sweep's name and :func:`convergence` row of the search whose
    gains are in use. Where several sweeps' searches have them (a search and its
    continuation), the one with the most trials."""
    used: dict[tuple[str, str], tuple[str, dict[str, Any]]] = {}
    for name, rows in sweeps.items():
        for c in convergence(rows, committed):
            key = (c["law"], c["conditions"])
            if c["in_use"] and (key not in used or c["trials"] > used[key][1]["trials"]):
                used[key] = (name, c)
    return used


def in_use_summary(sweeps: Mapping[str, Sequence[Mapping[str, Any]]],
                   committed: Mapping[str, Mapping[str, Mapping[str, float]]]) -> str:
    """One sentence: how many of the searches whose gains are in use
    (:func:`searches_in_use`) converged, and which did not (law, preset and the last
    half's gain)."""
    used = searches_in_use(sweeps, committed)
    open_ = [f"{law} {cond} ({100 * c['last_half_gain']:.1f} %)"
             for (law, cond), (_, c) in used.items() if not c["converged"]]
    text = (f"Of the {len(used)} searches whose gains are in use, "
            f"{len(used) - len(open_)} converged")
    return text + (f"; not: {', '.join(open_)}." if open_ else ".")


def of_unit(sweeps: Mapping[str, Sequence[Mapping[str, Any]]], unit: str
            ) -> dict[str, list[Mapping[str, Any]]]:
    """The rows of each sweep whose law's objective is in ``unit`` (sweeps without any
    left out)."""
    kept = {name: [r for r in rows if objective_unit(r["law"]) == unit]
            for name, rows in sweeps.items()}
    return {name: rows for name, rows in kept.items() if rows}


def fig_convergence(sweeps: Mapping[str, Sequence[Mapping[str, Any]]], path: Path,
                    unit: str = "m",
                    committed: Mapping[str, Mapping[str, Mapping[str, float]]] | None = None
                    ) -> None:
    """Best-so-far objective (in ``unit``) against the trial (log axes), a panel per
    preset and a line per law: given the ``committed`` gains, the search whose gains are
    in use (:func:`searches_in_use`; a continued search holds the earlier one's trials),
    else every sweep's, told apart by line style."""
    import matplotlib.pyplot as plt

    if committed is not None:
        lines = {(name, law, cond) for (law, cond), (name, _) in
                 searches_in_use(sweeps, committed).items()}
    else:
        lines = {(name, r["law"], r["conditions"]) for name, rows in sweeps.items()
                 for r in rows}
    presets = [c for c in CONDITIONS_ORDER if any(cond == c for _, _, cond in lines)]
    fig, axes = plt.subplots(1, max(1, len(presets)), figsize=(4.2 * max(1, len(presets)), 3.6),
                             squeeze=False)
    styles = ("-", "--", ":", "-.")
    for ax, cond in zip(axes[0], presets, strict=False):
        for k, (name, rows) in enumerate(sweeps.items()):
            for law in dict.fromkeys(r["law"] for r in rows if r["conditions"] == cond):
                if (name, law, cond) not in lines:
                    continue
                best = _best_so_far(rows, law, cond)
                ax.plot(np.arange(1, len(best) + 1), best,
                        "-" if committed is not None else styles[k % len(styles)],
                        color=policy_colour(law),
                        label=law if committed is not None else f"{law} ({name})")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(cond)
        ax.set_xlabel("trial")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel(f"best objective so far [{unit}]")
    legend: dict[str, Any] = {}
    for ax in axes[0]:  # every law's line, whichever panel holds it
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            legend.setdefault(label, handle)
    handles, labels = list(legend.values()), list(legend)
    rows_of_legend = -(-len(labels) // 4)
    fig.legend(handles, labels, loc="lower center", ncol=min(4, max(1, len(labels))),
               fontsize=7, bbox_to_anchor=(0.5, 0.0))
    fig.tight_layout(rect=(0, 0.04 + 0.045 * rows_of_legend, 1, 1))
    save_figure(fig, path)
