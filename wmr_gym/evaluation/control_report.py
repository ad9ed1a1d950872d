"""What a control reviewer reads beside the RMSE: the worst case, failures, constraints,
and robustness as scores.

* **Control metrics** (standard suite, per policy and preset, seeds pooled): the
  worst-case RMSE, CVaR at 0.5 (the mean of the worst half of the episodes); the
  failure rate (episodes whose track was lost); the steps at a constraint per
  episode (``constraint_steps``: the command clipped by the limits or riding them,
  :func:`~wmr_gym.evaluation.metrics.at_constraint`); the solver failures (MPC's
  failed solves, all episodes together), as safe-control-gym reports them.
* **Robustness scores** (robustness suite), after the RealAIGym leaderboard: for each
  axis (localization noise, delay, velocity-loop lag, slip, initial error), the share
  of its episodes, over every level of the axis, that kept the track with a position
  RMSE of at most :data:`ROBUSTNESS_THRESHOLD`.
* **The agents beyond the RMSE**: the best agent's command smoothness against the best
  law's per preset (:func:`smoothness_ratios`), and reverse driving per training run
  against the best law there (:func:`reverse_runs`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from wmr_gym.evaluation.figures import CONDITIONS_ORDER
from wmr_gym.evaluation.harness import policy_group
from wmr_gym.evaluation.metrics import cvar
from wmr_gym.evaluation.scenarios import ROBUSTNESS_UNITS

__all__ = ["ROBUSTNESS_THRESHOLD", "control_metrics", "control_md", "robustness_scores",
           "smoothness_ratios", "reverse_runs"]

Rows = Sequence[Mapping[str, Any]]

#: An episode of the robustness suite scores when it keeps the track with a position
#: RMSE of at most this [m] (about twice the good laws' median on the random references).
ROBUSTNESS_THRESHOLD = 0.05


def control_metrics(rows: Rows) -> dict[tuple[str, str], dict[str, float]]:
    """``(policy group, preset) -> {cvar_rmse [m], failure_rate, constraint_steps,
    solver_failures}`` of the standard suite's ``rows``."""
    cells: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in rows:
        if r["suite"] == "standard":
            cells.setdefault((policy_group(r["policy"]), r["conditions"]), []).append(r)
    out: dict[tuple[str, str], dict[str, float]] = {}
    for p in dict.fromkeys(key[0] for key in cells):
        for c in CONDITIONS_ORDER:
            mine = cells.get((p, c))
            if not mine:
                continue
            out[(p, c)] = {
                "cvar_rmse": cvar([r["position_rmse"] for r in mine], 0.5),
                "failure_rate": 1.0 - float(np.mean([r["success"] for r in mine])),
                "constraint_steps": float(np.mean([r.get("constraint_steps", np.nan)
                                                   for r in mine])),
                "solver_failures": float(np.sum([r.get("solver_failures", 0.0)
                                                 for r in mine])),
            }
    return out


def robustness_scores(rows: Rows, threshold: float = ROBUSTNESS_THRESHOLD
                      ) -> dict[tuple[str, str], float]:
    """``(policy group, axis) -> score``: the share of the axis's robustness-suite
    episodes that kept the track with a position RMSE of at most ``threshold`` [m]."""
    out: dict[tuple[str, str], list[bool]] = {}
    for r in rows:
        axis = str(r["scenario"]).split("/")[0]
        if r["suite"] != "robustness" or axis not in ROBUSTNESS_UNITS:
            continue
        ok = bool(r["success"]) and r["position_rmse"] <= threshold
        out.setdefault((policy_group(r["policy"]), axis), []).append(ok)
    return {key: float(np.mean(v)) for key, v in out.items()}


def smoothness_ratios(rows: Rows, entries: Sequence[Mapping[str, Any]] | None = None
                      ) -> list[dict[str, Any]]:
    """Per preset of the headline (``entries``, default
    :func:`~wmr_gym.evaluation.headline.headline` of ``rows``): the median command
    smoothness [1/s^2] of the best agent and of the best law, and their ratio (below 1:
    the agent's commands are smoother)."""
    from wmr_gym.evaluation.headline import headline

    std = [{**r, "policy": policy_group(r["policy"])} for r in rows if r["suite"] == "standard"]
    out = []
    for e in headline(rows) if entries is None else entries:
        if "agent" not in e:
            continue
        med = {p: float(np.median([r["smoothness"] for r in std if r["policy"] == p
                                   and r["conditions"] == e["conditions"]]))
               for p in (e["agent"], e["best_law"])}
        out.append({"conditions": e["conditions"], "agent": e["agent"], "law": e["best_law"],
                    "agent_smoothness": med[e["agent"]], "law_smoothness": med[e["best_law"]],
                    "ratio": med[e["agent"]] / med[e["best_law"]]})
    return out


def reverse_runs(rows: Rows, scenario: str = "reverse") -> list[dict[str, Any]]:
    """The caveats suite's reverse-driving scenario, each training run on its own: its
    median position RMSE [m], the share of episodes kept and the ratio to the best law
    there (the law, default or tuned gains, with the lowest median; MPC excluded)."""
    from wmr_gym.evaluation.harness import is_law, is_reference_law

    mine = [r for r in rows if r["suite"] == "caveats" and r["scenario"] == scenario]
    by_run: dict[str, list[Mapping[str, Any]]] = {}
    for r in mine:
        by_run.setdefault(r["policy"], []).append(r)
    median = {p: float(np.median([r["position_rmse"] for r in rs])) for p, rs in by_run.items()}
    laws = [p for p in by_run if is_reference_law(p)]
    if not laws:
        return []
    best = min(laws, key=median.__getitem__)
    return [{"run": p, "median": median[p], "kept": float(np.mean([r["success"] for r in rs])),
             "law": best, "law_median": median[best], "ratio": median[p] / median[best]}
            for p, rs in by_run.items() if not is_law(p)]


def _agents_md(rows: Rows, entries: Sequence[Mapping[str, Any]] | None) -> list[str]:
    """Smoothness against the best law, and reverse driving per training run."""
    md: list[str] = []
    smooth = smoothness_ratios(rows, entries)
    if smooth:
        md += ["## The agents beyond the RMSE", "",
               "Command smoothness (standard suite, median over episodes [1/s²]) of the "
               "headline's best agent against the best law, per preset:", "",
               "| conditions | agent | its smoothness | best law | its smoothness | ratio |",
               "|---|---|---|---|---|---|"]
        md += [f"| {s['conditions']} | {s['agent']} | {s['agent_smoothness']:.3f} | "
               f"{s['law']} | {s['law_smoothness']:.3f} | {s['ratio']:.2f} |" for s in smooth]
        md.append("")
    runs = reverse_runs(rows)
    if runs:
        md += ["Reverse driving (caveats suite, `reverse`), each training run on its own "
               f"against the best law there (`{runs[0]['law']}`, median "
               f"{runs[0]['law_median']:.3f} m):", "",
               "| run | median RMSE [m] | ratio to the law | episodes kept |", "|---|---|---|---|"]
        md += [f"| {r['run']} | {r['median']:.3f} | {r['ratio']:.2f} | {100 * r['kept']:.0f}% |"
               for r in runs]
        md.append("")
    return md


def control_md(rows: Rows, entries: Sequence[Mapping[str, Any]] | None = None) -> list[str]:
    """The report's sections of the tables (empty without their suites' rows);
    ``entries``: the headline of ``rows`` where the caller has it already."""
    md: list[str] = []
    metrics = control_metrics(rows)
    if metrics:
        presets = [c for c in CONDITIONS_ORDER if any(k[1] == c for k in metrics)]
        md += ["## Control metrics (standard suite)", "",
               "Per preset: the worst-case RMSE [m] (CVaR at 0.5: the mean of the worst half "
               "of the episodes) / the failure rate (track lost) / the steps at a constraint "
               "per episode (clipped by the limits or within 0.01 % of the box or the "
               "wheel-speed diamond) / the solver failures (MPC, all episodes). Seeds pooled.",
               "", "| policy | " + " | ".join(presets) + " |", "|---" * (len(presets) + 1) + "|"]
        for p in dict.fromkeys(k[0] for k in metrics):
            cells = []
            for c in presets:
                m = metrics.get((p, c))
                cells.append("–" if m is None else
                             f"{m['cvar_rmse']:.3f} / {100 * m['failure_rate']:.0f}% / "
                             f"{m['constraint_steps']:.0f} / {m['solver_failures']:.0f}")
            md.append(f"| {p} | " + " | ".join(cells) + " |")
        md.append("")
    scores = robustness_scores(rows)
    if scores:
        axes = [a for a in ROBUSTNESS_UNITS if any(k[1] == a for k in scores)]
        md += ["## Robustness scores", "",
               f"For each axis of the robustness suite: the share of its episodes, over every "
               f"level, that kept the track with a position RMSE of at most "
               f"{ROBUSTNESS_THRESHOLD} m (1 = every level passed; seeds pooled).", "",
               "| policy | " + " | ".join(axes) + " | mean |", "|---" * (len(axes) + 2) + "|"]
        for p in dict.fromkeys(k[0] for k in scores):
            values = [scores.get((p, a), np.nan) for a in axes]
            md.append(f"| {p} | " + " | ".join(f"{v:.2f}" for v in values)
                      + f" | {np.nanmean(values):.2f} |")
        md.append("")
    return md + _agents_md(rows, entries)
