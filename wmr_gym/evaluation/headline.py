"""The benchmark's headline: one statistic, the same in the report and the README.

**The headline statistic** is the interquartile mean (IQM) of the position RMSE on the
standard suite, each agent's training seeds pooled, with its 95 % stratified bootstrap
CI (:mod:`~wmr_gym.evaluation.statistics`), against **the best law**: the law with the
lowest IQM among every analytical law with default or tuned gains (the open loop
and nonlinear MPC excluded). The best MPC variant is shown beside them as the upper
reference row. An agent is *better* than the best law when the CI of
``IQM(agent) - IQM(best law)`` lies below zero, *worse* when it lies above, and *on
par* otherwise. Why the IQM: it discards the best and the worst quarter of the
episodes, so a few diverging episodes do not decide it (as they can a mean), yet it
uses half of the data (a median uses one point), and its stratified bootstrap gives
the CI of a difference; the median tables of the report are descriptive.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from wmr_gym.evaluation.harness import (
    OPEN_LOOP,
    is_law,
    is_predictive,
    is_reference_law,
    policy_group,
)
from wmr_gym.evaluation.statistics import iqm_difference_ci, strata, stratified_iqm_ci

__all__ = ["OPEN_LOOP", "HEADLINE_STATISTIC", "headline", "headline_lines", "headline_table",
           "read_headline", "README_START", "README_END"]

#: One line that names the statistic (report, README, leaderboard).
HEADLINE_STATISTIC = ("IQM of the position RMSE [m] on the standard suite (seeds pooled), "
                      "95 % stratified bootstrap CI; the best law is the lowest IQM of every "
                      "law with default or tuned gains (MPC is the reference row beside "
                      "them); better/worse: the CI of the difference excludes zero")
#: The markers of the generated block in README.md.
README_START, README_END = "<!-- headline:start -->", "<!-- headline:end -->"

CONDITIONS = ("ideal", "realistic", "harsh")


def headline(rows: Sequence[Mapping[str, Any]], metric: str = "position_rmse",
             suite: str = "standard") -> list[dict[str, Any]]:
    """Per conditions preset: the best law and the best agent (lowest IQM) of the
    ``suite``'s ``rows`` (training runs pooled by :func:`policy_group`), their IQMs
    with CIs, the ratio and the CI of the difference, and the verdict. The best law is
    chosen on the same suite (``"holdout"``: the held-out references)."""
    std = [{**r, "policy": policy_group(r["policy"])} for r in rows if r["suite"] == suite]
    out = []
    for cond in CONDITIONS:
        where = {"conditions": cond}
        names = list(dict.fromkeys(r["policy"] for r in std if r["conditions"] == cond))
        laws = [p for p in names if is_reference_law(p)]
        mpcs = [p for p in names if is_predictive(p)]
        agents = [p for p in names if not is_law(p)]
        if not laws:
            continue
        groups = {p: strata(std, p, metric, where) for p in [*laws, *mpcs, *agents]}
        stats = {p: stratified_iqm_ci(groups[p]) for p in groups}
        best_law = min(laws, key=lambda p: stats[p][0])
        row: dict[str, Any] = {"conditions": cond, "best_law": best_law,
                               "law_iqm": stats[best_law]}
        if mpcs:
            mpc = min(mpcs, key=lambda p: stats[p][0])
            row.update(mpc=mpc, mpc_iqm=stats[mpc])
        if agents:
            agent = min(agents, key=lambda p: stats[p][0])
            diff = iqm_difference_ci(groups[agent], groups[best_law])
            verdict = "better" if diff[2] < 0 else "worse" if diff[1] > 0 else "on par"
            row.update(agent=agent, agent_iqm=stats[agent], difference=diff, verdict=verdict,
                       ratio=stats[agent][0] / stats[best_law][0])
        out.append(row)
    return out


def _ci(t: tuple[float, float, float]) -> str:
    return f"{t[0]:.3f} [{t[1]:.3f}, {t[2]:.3f}]"


def headline_table(entries: Sequence[Mapping[str, Any]]) -> list[str]:
    """The headline as Markdown table lines."""
    mpc = any("mpc" in e for e in entries)
    lines = ["| conditions | best agent | its IQM [m] | best law | its IQM [m] | ratio | "
             "Δ IQM [m] | agent vs law |" + (" best MPC (reference) | its IQM [m] |" if mpc
                                             else ""),
             "|---|---|---|---|---|---|---|---|" + ("---|---|" if mpc else "")]
    for e in entries:
        tail = (f" {e['mpc']} | {_ci(e['mpc_iqm'])} |" if "mpc" in e
                else " – | – |" if mpc else "")
        if "agent" not in e:
            lines.append(f"| {e['conditions']} | – | – | {e['best_law']} | "
                         f"{_ci(e['law_iqm'])} | – | – | – |" + tail)
            continue
        lines.append(f"| {e['conditions']} | {e['agent']} | {_ci(e['agent_iqm'])} | "
                     f"{e['best_law']} | {_ci(e['law_iqm'])} | {e['ratio']:.2f} | "
                     f"{_ci(e['difference'])} | **{e['verdict']}** |" + tail)
    return lines


def headline_lines(entries: Sequence[Mapping[str, Any]]) -> list[str]:
    """The five-line summary that opens the report: one line per preset, then the
    statistic."""
    lines = []
    for e in entries:
        mpc = (f" Nonlinear MPC (reference row): `{e['mpc']}`, IQM {e['mpc_iqm'][0]:.3f} m."
               if "mpc" in e else "")
        if "agent" in e:
            relation = "with" if e["verdict"] == "on par" else "than"
            lines.append(f"- **{e['conditions']}**: the best agent `{e['agent']}` is "
                         f"**{e['verdict']}** {relation} the best law `{e['best_law']}` "
                         f"(IQM {e['agent_iqm'][0]:.3f} vs {e['law_iqm'][0]:.3f} m, ratio "
                         f"{e['ratio']:.2f}, Δ {_ci(e['difference'])} m).{mpc}")
        else:
            lines.append(f"- **{e['conditions']}**: the best law is `{e['best_law']}` "
                         f"(IQM {e['law_iqm'][0]:.3f} m); no agent was run.{mpc}")
    return [*lines, f"- The statistic: {HEADLINE_STATISTIC}."]


def read_headline(report: str | Path, suite: str = "standard") -> list[dict[str, Any]]:
    """:func:`headline` of a report folder's ``results.csv`` on ``suite``."""
    from wmr_gym.evaluation.compare import read_results

    return headline(read_results(Path(report) / "results.csv"), suite=suite)
