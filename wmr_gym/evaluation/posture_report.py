"""The posture section of the evaluation report: tables, the textbook figure of paths
from a ring of starts to one goal, and the goal error over time."""

from __future__ import annotations

import csv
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
from wmr_gym.evaluation.harness import policy_group, policy_groups, run_suite
from wmr_gym.evaluation.metrics import grid
from wmr_gym.evaluation.posture import (
    POSTURE_BASELINES,
    POSTURE_LAWS,
    POSTURE_METRICS,
    POSTURE_TUNED_LAWS,
    PostureScenario,
    PostureTrace,
    run_posture_episodes,
)

__all__ = ["RING_STARTS", "posture_comparison", "posture_section", "ring_traces",
           "run_posture_suite"]

Rows = Sequence[Mapping[str, Any]]

#: The ring of the paths figure: 12 starts 1.5 m around the goal (0, 0, 0), all
#: facing +x, so the goal lies ahead, beside and behind them.
RING_STARTS = np.array([(1.5 * np.cos(a), 1.5 * np.sin(a), 0.0)
                        for a in np.linspace(0, 2 * np.pi, 12, endpoint=False)])


def run_posture_suite(policies: Mapping[str, Any], scenarios: Sequence[PostureScenario],
                      seed: int = 0, progress: bool = True, suite: str = "posture"
                      ) -> list[dict[str, Any]]:
    """Every policy on every posture scenario, the same seeds for all: one row per
    (policy, scenario, episode) with the metrics of :data:`POSTURE_METRICS`
    (:func:`~wmr_gym.evaluation.harness.run_suite` with the posture runner)."""
    return run_suite(policies, scenarios, seed, suite, progress)[0]


def ring_traces(policies: Mapping[str, Any], conditions: str = "ideal", seed: int = 0,
                duration: float = 20.0) -> dict[str, list[PostureTrace]]:
    """Each policy's episodes from :data:`RING_STARTS` to the goal (0, 0, 0)."""
    sc = PostureScenario("ring", "any", conditions, episodes=len(RING_STARTS),
                         duration=duration)
    options = {"initial_pose": RING_STARTS, "goal_pose": (0.0, 0.0, 0.0)}
    return {name: run_posture_episodes(f, sc, seed, options)[1] for name, f in policies.items()}


def _table(rows: Rows, metric: str, fmt: Any, key: str = "conditions") -> list[str]:
    """A Markdown table of ``fmt(values)`` per policy and ``key``."""
    cells, policies, columns, lines = grid(rows, "policy", key, metric)
    for p in policies:
        lines.append(f"| {p} | " + " | ".join(fmt(cells[(p, c)]) for c in columns) + " |")
    return lines


def _percent(values: Sequence[float]) -> str:
    return f"{100 * np.mean(values):.0f}%" if len(values) else "—"


def _median_finite(values: Sequence[float]) -> str:
    finite = [v for v in values if np.isfinite(v)]
    return f"{np.median(finite):.2f}" if finite else "—"


def posture_comparison(rows: Rows, agents: Sequence[str], laws: Sequence[str],
                       mpcs: Sequence[str] = ()) -> list[dict[str, Any]]:
    """Each agent against the best law, per conditions preset, and the best of
    ``mpcs`` (nonlinear MPC, the reference row) beside them.

    The best law (and MPC) has the highest success rate (ties: the shortest median
    time to success). Times are medians over the successful episodes [s]; ``ratio``
    is the agent's over the best law's.
    """
    out = []
    for cond in CONDITIONS_ORDER:
        sub = [r for r in rows if r["conditions"] == cond]
        if not sub:
            continue
        success = {p: float(np.mean([r["success"] for r in sub if r["policy"] == p]))
                   for p in [*laws, *agents, *mpcs]}
        times = {p: [r["time_to_success"] for r in sub if r["policy"] == p and r["success"]]
                 for p in [*laws, *agents, *mpcs]}
        median = {p: float(np.median(t)) if t else np.inf for p, t in times.items()}
        best = max(laws, key=lambda p: (success[p], -median[p]))
        mpc = max(mpcs, key=lambda p: (success[p], -median[p])) if mpcs else None
        for a in agents:
            out.append({"conditions": cond, "agent": a, "agent_success": success[a],
                        "mpc": mpc, "mpc_success": success.get(mpc, np.nan),
                        "mpc_time": median.get(mpc, np.nan),
                        "best_law": best, "best_law_success": success[best],
                        "beats_every_law": all(success[a] > success[law] for law in laws),
                        "agent_time": median[a], "best_law_time": median[best],
                        "time_ratio": median[a] / median[best] if np.isfinite(median[best])
                        else np.nan})
    return out


def fig_ring(traces: Mapping[str, list[PostureTrace]], path: Path, title: str) -> None:
    """The textbook picture: one panel per policy, the paths from the ring of starts."""
    names = list(traces)
    cols = min(4, len(names))
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.2 * rows), squeeze=False)
    for ax, name in zip(axes.ravel(), names, strict=False):
        for tr in traces[name]:
            ax.plot(tr.pose[:, 0], tr.pose[:, 1], lw=0.9,
                    color="tab:blue" if tr.success else "tab:red")
            ax.plot(*tr.pose[0, :2], "o", ms=3, color="0.3")
        ax.annotate("", xy=(0.35, 0), xytext=(0, 0),
                    arrowprops={"arrowstyle": "->", "color": "k", "lw": 1.5})
        ax.plot(0, 0, "k*", ms=9)
        ax.set_title(name, fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlim(-2.6, 2.6)
        ax.set_ylim(-2.6, 2.6)
        ax.set_xlabel("x [m] (goal frame)", fontsize=8)
        ax.set_ylabel("y [m]", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)


def fig_goal_error(traces: Mapping[str, list[PostureTrace]], path: Path, title: str) -> None:
    """``||e||``, ``rho`` and ``|e3|`` over time (log scale), median over the ring."""
    styles = policy_styles(list(traces))
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    labels = ("||e|| = sqrt(e1² + e2² + e3²) [m, rad]", "rho [m]", "|e3| [rad]")
    for name, trs in traces.items():
        n = max(len(t.rho) for t in trs)

        def padded(f: Any, trs: list[PostureTrace] = trs, n: int = n) -> np.ndarray:
            # an episode that ended early (success) holds its last value
            return np.array([np.pad(f(t), (0, n - len(t.rho)), mode="edge") for t in trs])

        series = (padded(lambda t: np.linalg.norm(t.error, axis=1)), padded(lambda t: t.rho),
                  padded(lambda t: np.abs(t.error[:, 2])))
        time = trs[0].dt * np.arange(n)
        for ax, values in zip(axes, series, strict=True):
            ax.semilogy(time, np.maximum(np.median(values, axis=0), 1e-6), lw=1.2, label=name,
                        **styles[name])
    for ax, label in zip(axes, labels, strict=True):
        ax.set_xlabel("t [s]")
        ax.set_ylabel(label, fontsize=8)
        ax.grid(which="both", color="0.93")
    axes[1].axhline(0.02, color="0.5", lw=0.8, ls=":")
    axes[2].axhline(0.05, color="0.5", lw=0.8, ls=":")
    fig.suptitle(title, fontsize=10)
    legend_below(fig, axes, min(len(traces), 6))
    save_figure(fig, path)


def posture_section(folder: Path, rows: Rows, policies: Mapping[str, Any],
                    scenarios: Sequence[PostureScenario], seed: int) -> list[str]:
    """Write ``posture_results.csv`` (a row per episode of every run) and the figures into
    ``folder``; the Markdown lines. The tables show one row per policy group, an agent's
    training runs ``<algo>_s<seed>`` pooled (:func:`~wmr_gym.evaluation.harness.policy_group`),
    and a table of each run's success; a figure shows a group's first run."""
    with open(folder / "posture_results.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    run_rows = rows
    members = policy_groups(list(policies))
    first = {g: runs[0] for g, runs in members.items()}
    names = list(members)
    rows = [{**r, "policy": policy_group(r["policy"])} for r in run_rows]
    laws = [n for n in names if n in (*POSTURE_LAWS, *POSTURE_TUNED_LAWS)]
    mpcs = [n for n in names if n in POSTURE_BASELINES and n not in POSTURE_LAWS]
    # the factories of posture_baseline_factories say whether they are posture laws
    agents = [g for g, n in first.items() if getattr(policies[n], "posture_law", None) is None]
    pooled = [g for g in agents if len(members[g]) > 1]
    goals = list(dict.fromkeys(str(sc.goals) for sc in scenarios))
    md = ["## Posture regulation (wmr_gym/UnicyclePosture-v0)", "",
          f"Drive to a goal pose; success = within 0.02 m and 0.05 rad of it for 0.5 s (true "
          f"pose). Goal distributions {', '.join(goals)} x ideal/realistic/harsh, "
          f"{scenarios[0].episodes} episodes each, the same seeds for every policy; "
          f"{sum(r['policy'] == first[names[0]] for r in run_rows)} episodes per policy "
          "and run in all. The tracking laws "
          f"({', '.join(n for n in names if n not in (*laws, *mpcs, *agents))}) run with "
          "v_d = omega_d = 0: the caveat that motivates the posture laws. "
          + (f"{', '.join(mpcs)}: nonlinear MPC (the exact unicycle over a 4 s horizon, "
             "the nominal model), the upper reference row: it is not one of the laws the "
             "agents are measured against. " if mpcs else "")
          + "Results: `posture_results.csv`.", "",
          "### Success rate", "", *_table(rows, "success", _percent), "",
          "### Median time to success [s] (successful episodes)", "",
          *_table(rows, "time_to_success", _median_finite), "",
          "### Direction reversals (cusps) per episode, mean", "",
          *_table(rows, "reversals", lambda v: f"{np.mean(v):.2f}" if v else "—"), "",
          "### Median final position error [m] / heading error [rad]", ""]
    pos, order, columns, header = grid(rows, "policy", "conditions", "final_position_error")
    head = grid(rows, "policy", "conditions", "final_heading_error")[0]
    md += header
    for p in order:
        md.append(f"| {p} | " + " | ".join(
            f"{np.median(pos[(p, c)]):.3g} / {np.median(head[(p, c)]):.3g}"
            for c in columns) + " |")
    md += ["", "### Success rate by goal distribution (all conditions)", "",
           *_table(rows, "success", _percent, key="goals"), "",
           "### Other metrics (median over the suite)", "",
           "| policy | " + " | ".join(f"{m} [{u}]" for m, u in POSTURE_METRICS.items()
                                      if m not in ("success", "time_to_success")) + " |",
           "|---" * (len(POSTURE_METRICS) - 1) + "|"]
    for p in names:
        vals = [np.median([r[m] for r in rows if r["policy"] == p]) for m in POSTURE_METRICS
                if m not in ("success", "time_to_success")]
        md.append(f"| {p} | " + " | ".join(f"{v:.3g}" for v in vals) + " |")
    if agents and laws:
        md += ["", "### Agents against the posture laws", "",
               "The best law: the highest success rate (ties: the shortest median time). "
               "Targets: harsh: the agent's success rate above every law's; realistic: its "
               "median time to success within 1.2x of the best law's.", "",
               "| conditions | agent | success | best law | its success | beats every law | "
               "agent time [s] | best law's time [s] | ratio |"
               + (" best MPC (reference) | its success | its time [s] |" if mpcs else ""),
               "|---" * (12 if mpcs else 9) + "|"]
        for c in posture_comparison(rows, agents, laws, mpcs):
            md.append(f"| {c['conditions']} | {c['agent']} | {100 * c['agent_success']:.0f}% | "
                      f"{c['best_law']} | {100 * c['best_law_success']:.0f}% | "
                      f"{'yes' if c['beats_every_law'] else 'no'} | {c['agent_time']:.2f} | "
                      f"{c['best_law_time']:.2f} | {c['time_ratio']:.2f} |"
                      + (f" {c['mpc']} | {100 * c['mpc_success']:.0f}% | {c['mpc_time']:.2f} |"
                         if mpcs else ""))
    if pooled:
        md += ["", "### Agents over training seeds: success rate per run", "",
               *_table([r for r in run_rows if policy_group(r["policy"]) in pooled],
                       "success", _percent)]
    for cond in ("ideal", "realistic"):
        traces = ring_traces({g: policies[n] for g, n in first.items()}, cond, seed)
        fig_ring(traces, folder / f"posture_paths_{cond}.png",
                 f"Paths from 12 starts facing +x, 1.5 m around the goal (star, heading +x), "
                 f"{cond} conditions (blue: success, red: none within 20 s)")
        md += ["", f"![posture paths, {cond}](posture_paths_{cond}.png)"]
        if cond == "realistic":
            fig_goal_error(traces, folder / "posture_error.png",
                           "Goal error over time, median over the ring, realistic conditions "
                           "(dotted: the success tolerance)")
            md += ["", "![posture goal error](posture_error.png)"]
    return [*md, ""]
