"""The report's aggregate statistics of the standard suite: IQM with stratified
bootstrap CIs, normalized scores, probabilities of improvement and performance
profiles (:mod:`wmr_gym.evaluation.statistics`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wmr_gym.evaluation.figures import (
    CONDITIONS_ORDER,
    legend_below,
    plt,
    policy_styles,
    save_figure,
)
from wmr_gym.evaluation.harness import OPEN_LOOP
from wmr_gym.evaluation.statistics import (
    iqm,
    iqm_difference_ci,
    normalized_scores,
    performance_profile,
    probability_of_improvement,
    strata,
    stratified_iqm_ci,
)

__all__ = ["OPEN_LOOP", "aggregate_table", "fig_profiles", "seed_table", "seeds_section",
           "statistics_section"]

Rows = Sequence[Mapping[str, Any]]



def aggregate_table(rows: Rows, policies: Sequence[str], laws: Sequence[str],
                    metric: str = "position_rmse") -> list[dict[str, Any]]:
    """Per conditions preset and policy: IQM of ``metric`` with its CI, the
    normalized score's IQM with its CI (0: open loop, 100: the best law of the
    preset, per scenario by medians), ``P(policy better than the best law)``
    with its CI, and the CI of ``IQM(policy) - IQM(best law)``."""
    out = []
    for cond in CONDITIONS_ORDER:
        where = {"conditions": cond}
        if not any(r["conditions"] == cond for r in rows):
            continue
        groups = {p: strata(rows, p, metric, where) for p in policies}
        stats = {p: stratified_iqm_ci(groups[p]) for p in policies}
        best = min(laws, key=lambda p: stats[p][0])
        anchors = [(float(np.median(z)), float(np.median(h)))
                   for z, h in zip(groups[OPEN_LOOP], groups[best], strict=True)]
        for p in policies:
            scores = [normalized_scores(g, z, h) for g, (z, h) in zip(groups[p], anchors,
                                                                    strict=True)]
            row = {"conditions": cond, "policy": p, "best_law": best, "iqm": stats[p],
                   "score": stratified_iqm_ci(scores)}
            if p != best:
                row["improvement"] = probability_of_improvement(groups[p], groups[best])
                row["difference"] = iqm_difference_ci(groups[p], groups[best])
            out.append(row)
    return out


def _ci(triple: tuple[float, float, float], fmt: str = "{:.3f}") -> str:
    return f"{fmt.format(triple[0])} [{fmt.format(triple[1])}, {fmt.format(triple[2])}]"


def fig_profiles(rows: Rows, policies: Sequence[str], path: Path,
                 metric: str = "position_rmse") -> None:
    """Performance profiles: the fraction of episodes with ``metric`` at or below
    each threshold (log axis), one panel per conditions preset."""
    styles = policy_styles(policies)
    values = [float(r[metric]) for r in rows if r[metric] != "" and float(r[metric]) > 0]
    thresholds = np.geomspace(max(1e-4, min(values)), max(values), 200)
    fig, axes = plt.subplots(1, len(CONDITIONS_ORDER), figsize=(12, 3.8), sharey=True)
    for ax, cond in zip(axes, CONDITIONS_ORDER, strict=True):
        for p in policies:
            v = [float(r[metric]) for r in rows if r["policy"] == p and r["conditions"] == cond]
            if v:
                ax.step(thresholds, performance_profile(v, thresholds), where="post", lw=1.3,
                        label=p, **styles[p])
        ax.set_xscale("log")
        ax.set_title(cond, fontsize=9)
        ax.set_xlabel("position RMSE threshold τ [m]")
        ax.grid(which="both", color="0.93")
    axes[0].set_ylabel("fraction of episodes\nwith RMSE ≤ τ")
    legend_below(fig, axes, min(len(policies), 7))
    save_figure(fig, path)


def statistics_section(folder: Path, rows: Rows, policies: Sequence[str],
                       laws: Sequence[str]) -> list[str]:
    """The Markdown lines of the aggregate statistics; writes ``profiles.png``."""
    if OPEN_LOOP not in policies or not laws:
        return []
    lines = ["## Aggregate statistics (standard suite)", "",
             "Interquartile mean (IQM) of the position RMSE [m] over (runs x) scenarios x "
             "episodes, with 95 % stratified bootstrap CIs (the episodes of each scenario, "
             "of all runs of an agent, resampled separately, 2000 resamples, "
             "`scipy.stats.bootstrap`). Normalized score per "
             f"scenario: 0 = open loop (`{OPEN_LOOP}`), 100 = the preset's best analytical "
             f"law by IQM among {', '.join(f'`{law}`' for law in laws)}, from the scenario's "
             "medians; its IQM over episodes "
             "(above 100: better than that law). P(better) = the probability that an episode "
             "of the policy has a lower RMSE than one of the best law in the same scenario "
             "(ties one half), averaged over scenarios. Δ IQM = IQM(policy) − IQM(best law) "
             "with its CI (below zero: better beyond the resampling noise).", "",
             "| conditions | policy | IQM RMSE [m] | normalized score | P(better than best "
             "law) | Δ IQM vs best law [m] |", "|---|---|---|---|---|---|"]
    for row in aggregate_table(rows, policies, laws):
        best = row["policy"] == row["best_law"]
        lines.append(
            f"| {row['conditions']} | {row['policy']}{' (best law)' if best else ''} | "
            f"{_ci(row['iqm'])} | {_ci(row['score'], '{:.0f}')} | "
            f"{'–' if best else _ci(row['improvement'], '{:.2f}')} | "
            f"{'–' if best else _ci(row['difference'])} |")
    fig_profiles(rows, list(policies), folder / "profiles.png")
    return [*lines, "", "![performance profiles](profiles.png)", ""]


def seed_table(rows: Rows, members: Mapping[str, Sequence[str]], laws: Sequence[str],
               metric: str = "position_rmse") -> list[dict[str, Any]]:
    """Per conditions preset and policy group of several runs (training seeds): the
    IQM of ``metric`` of each run, their mean and standard deviation (``ddof=1``),
    and how many runs have a lower IQM than the preset's best law.

    ``rows`` are per run (``policy`` is the run's name); ``members`` maps each
    group to its runs' names. Without ``laws`` there is nothing to compare with: no rows.
    """
    out: list[dict[str, Any]] = []
    if not laws:
        return out
    for cond in CONDITIONS_ORDER:
        sub = [r for r in rows if r["conditions"] == cond]
        if not sub:
            continue

        def pooled(names: Sequence[str], sub: Rows = sub) -> float:
            return float(iqm([float(r[metric]) for r in sub if r["policy"] in names]))

        law_iqm = {law: pooled(members.get(law, [law])) for law in laws}
        best = min(law_iqm, key=law_iqm.__getitem__)
        for group, runs in members.items():
            if len(runs) < 2:
                continue
            per_run = [pooled([n]) for n in runs]
            out.append({"conditions": cond, "policy": group, "runs": list(runs),
                        "iqm_per_run": per_run, "mean": float(np.mean(per_run)),
                        "sd": float(np.std(per_run, ddof=1)), "best_law": best,
                        "best_law_iqm": law_iqm[best],
                        "runs_better": sum(v < law_iqm[best] for v in per_run)})
    return out


def seeds_section(rows: Rows, members: Mapping[str, Sequence[str]],
                  laws: Sequence[str]) -> list[str]:
    """The Markdown lines of :func:`seed_table` (none without a group of several runs)."""
    table_rows = seed_table(rows, members, laws)
    if not table_rows:
        return []
    lines = ["### Agents over training seeds", "",
             "Each training run's IQM position RMSE [m] on the standard suite (runs in "
             "seed order), the mean ± standard deviation over runs, and how many runs beat "
             "the preset's best law on its own. The tables above pool the runs.", "",
             "| conditions | agent | IQM per run [m] | mean ± sd [m] | best law (IQM) | "
             "runs better |", "|---|---|---|---|---|---|"]
    for r in table_rows:
        lines.append(f"| {r['conditions']} | {r['policy']} | "
                     f"{', '.join(f'{v:.3f}' for v in r['iqm_per_run'])} | "
                     f"{r['mean']:.3f} ± {r['sd']:.3f} | {r['best_law']} "
                     f"({r['best_law_iqm']:.3f}) | {r['runs_better']}/{len(r['runs'])} |")
    return [*lines, ""]
