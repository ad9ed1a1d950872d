"""The evaluation report: run suites for baselines and agents, write tables and figures.

:func:`generate_report` is what ``baselines/report.py`` (the main report,
agents included when present) and ``agents/evaluate.py`` run. The report is
written into a temporary folder and moved into place at the end, so an
interrupted run leaves no half-written report.
"""

from __future__ import annotations

import csv
import json
import os
import platform
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wmr_gym import ENV_ID
from wmr_gym.controllers import BASELINES
from wmr_gym.controllers.gains import OBJECTIVES, TUNED_GAINS, check_gains_file, tuned_gains
from wmr_gym.core.outputs import (
    check_output_dir,
    portable_path,
    replace_output_dir,
    software_versions,
)
from wmr_gym.core.validation import check_integer
from wmr_gym.evaluation.control_report import control_md
from wmr_gym.evaluation.figures import (
    animation,
    fig_bars,
    fig_error_log,
    fig_overlays,
    fig_robustness,
)
from wmr_gym.evaluation.frontier import frontier_md
from wmr_gym.evaluation.harness import (
    TRACKING_TASK,
    TUNED_SUFFIX,
    PolicyFactory,
    Trace,
    baseline_factories,
    is_law,
    is_predictive,
    is_reference_law,
    policy_group,
    policy_groups,
    run_suite,
    tuned_preset,
)
from wmr_gym.evaluation.headline import headline, headline_lines, headline_table
from wmr_gym.evaluation.metrics import METRICS, grid, median_ci
from wmr_gym.evaluation.posture import POSTURE_BASELINES, POSTURE_TASK, posture_law_name
from wmr_gym.evaluation.posture_report import posture_section
from wmr_gym.evaluation.runner import task_of
from wmr_gym.evaluation.scenarios import Scenario, robustness_label
from wmr_gym.evaluation.stats_report import seeds_section, statistics_section
from wmr_gym.evaluation.suites import get_suite

__all__ = ["REPORT_KIND", "generate_report", "mean_table", "resolve_inputs",
           "table"]

#: The kind of output folder a report is (:mod:`wmr_gym.core.outputs`).
REPORT_KIND = "report"

Rows = Sequence[Mapping[str, Any]]


def table(rows: Rows, row_key: str, col_key: str, metric: str, fmt: str = "{:.3f}",
          ci: bool = True, labels: Mapping[Any, str] | None = None) -> str:
    """Markdown table of medians (with 95% bootstrap CI) of ``metric``; ``labels``
    heads the columns (see :func:`~wmr_gym.evaluation.metrics.grid`)."""
    cells, rks, cks, lines = grid(rows, row_key, col_key, metric, labels)
    for rk in rks:
        vals = []
        for ck in cks:
            med, lo, hi = median_ci(cells[(rk, ck)])
            vals.append(fmt.format(med) + (f" [{fmt.format(lo)}, {fmt.format(hi)}]" if ci else ""))
        lines.append(f"| {rk} | " + " | ".join(vals) + " |")
    return "\n".join(lines)


def mean_table(rows: Rows, row_key: str, col_key: str, metric: str) -> str:
    """Markdown table of means of a 0/1 metric, as percentages."""
    cells, rks, cks, lines = grid(rows, row_key, col_key, metric)
    for rk in rks:
        lines.append(f"| {rk} | " + " | ".join(f"{100 * np.mean(cells[(rk, ck)]):.0f}%"
                                                for ck in cks) + " |")
    return "\n".join(lines)


def _describe(name: str, factory: Any) -> Any:
    if getattr(factory, "posture_law", False):  # a posture row ("nmpc" is one on both tasks)
        law = posture_law_name(name)
        cls, fixed = POSTURE_BASELINES[law]
        if law != name:
            return {"law": cls.__name__, "gains": {**fixed, "tuned": "wmr_gym/data/"
                                                   "tuned_gains.json, by preset"}}
        return {"law": cls.__name__, "gains": fixed}
    if name in BASELINES:
        return BASELINES[name].__name__
    if is_law(name):
        return {"law": BASELINES[name[: -len(TUNED_SUFFIX)]].__name__,
                "gains": "tuned (wmr_gym/data/tuned_gains.json, by preset)"}
    source = portable_path(str(getattr(factory, "source", name)))
    return {"agent": source, "env_kwargs": getattr(factory, "env_kwargs", {})}


def _holdout_md(run_rows: Rows, suites: Mapping[str, Sequence[Any]]) -> list[str]:
    """The headline's comparison repeated on the held-out suite (when it was run)."""
    held = headline(run_rows, suite="holdout")
    if not held:
        return []
    scenarios = suites["holdout"]
    families = ", ".join(dict.fromkeys(sc.trajectory for sc in scenarios))
    errors = ", ".join(dict.fromkeys(str(sc.initial_error) for sc in scenarios))
    return ["## Held-out references", "",
            f"The headline's comparison on the held-out suite: reference families "
            f"{families} and initial errors {errors} (`wmr_gym.evaluation.scenarios."
            "holdout_suite`), which no agent trained or was selected on and no gain was "
            f"tuned on; {scenarios[0].episodes} episodes a scenario; the best law is chosen "
            "on this suite.", "", *headline_lines(held)[:-1], "", *headline_table(held), ""]


def _tuning_md(folder: Path) -> list[str]:
    """The gain sweeps' convergence, from the committed trials tables (none: no section)."""
    from wmr_gym.core.package_data import TUNING
    from wmr_gym.evaluation.tuning_report import (
        CONVERGED_RTOL,
        convergence_md,
        fig_convergence,
        in_use_summary,
        of_unit,
        read_trials,
    )

    sweeps = {p.stem: read_trials(p) for p in sorted(TUNING.glob("*.csv"))}
    if not sweeps:
        return []
    committed = check_gains_file()["gains"]
    figures = []
    for unit, (png, what) in {"m": ("tuning.png", "tracking laws"),
                              "s": ("tuning_posture.png", "posture laws")}.items():
        kept = of_unit(sweeps, unit)
        if kept:
            fig_convergence(kept, folder / png, unit, committed)
            figures += [f"![best objective so far against the trial, {what}: the searches "
                        f"whose gains are in use]({png})", ""]
    return ["## Gain tuning: convergence", "",
            "The laws' gains (`wmr-gym sweep gains`, Optuna TPE on Ray, with the tuning "
            "seeds) from each committed sweep (`baselines/tuning/<sweep>.csv`). The "
            "objectives: " + "; ".join(OBJECTIVES.values()) + ". Compute: the trials' own "
            f"seconds, one core each. Converged: the last half of the trials improved the "
            f"best by at most {100 * CONVERGED_RTOL:.0f} %. Gains in use: the search's "
            "best trial has the committed gains (`wmr_gym/data/tuned_gains.json`) of its "
            "law and preset; a later sweep replaced the others, or continued them "
            "(`--continue-from`: its table holds the earlier trials, then the new ones).",
            "", *convergence_md(sweeps, committed), "", in_use_summary(sweeps, committed), "",
            *figures]


def _provenance_md(command: str, seed: int, timings: Mapping[str, float]) -> list[str]:
    """How the report was made: the command, the machine, the run times, what is
    reproducible where."""
    return [f"Generated by `{command}` (seed {seed}) on a {os.cpu_count()}-core machine, Python "
            f"{platform.python_version()}. Every policy sees the same seeds: the same "
            "initial poses, references, slip factors and noise.", "",
            "Suite run times (measured in this run): " + ", ".join(
                f"{k} {v:.1f} s" for k, v in timings.items()) + ".", "",
            "Reproducibility (docs/reproducibility.md): with the versions and code paths "
            "in `config.json`, the analytical laws' rows of `results.csv` and "
            "`posture_results.csv` come out bit for bit the same on the same CPU (all "
            "columns but `compute_us`, a measured time), and within 1e-12 relative on "
            "another x86-64 CPU. The agents' rows can differ "
            "across CPUs and torch builds: their networks' floating-point rounding depends on "
            "the kernels torch picks for the CPU, and the closed loop amplifies a difference "
            "in the last digit of one action into a different episode. "
            "`tests/test_reproduce.py` runs the main job and compares it with the committed "
            "reference: the laws exactly on the same CPU and within 1e-12 on another, the "
            "agents' medians per suite and conditions within 5 % and their success rates "
            "within 5 points.", ""]


def _standard_md(folder: Path, rows: Rows, run_rows: Rows, traces: Mapping[Any, Trace],
                 names: Sequence[str], members: Mapping[str, Sequence[str]],
                 reference_laws: Sequence[str], suites: Mapping[str, Sequence[Any]]
                 ) -> list[str]:
    """The standard suite's section (its figures written into ``folder``)."""
    std = [r for r in rows if r["suite"] == "standard"]
    if not std:
        return []
    md = ["## Standard suite: median position RMSE [m] with 95% bootstrap CI", "",
          "Every reference family x ideal/realistic/harsh x small/large initial error, "
          f"{suites['standard'][0].episodes} episodes each. Point B tracks the square "
          "as a path for B (error measured at B).", "",
          table(std, "policy", "conditions", "position_rmse"), ""]
    md += statistics_section(folder, std, names, reference_laws)
    md += seeds_section([r for r in run_rows if r["suite"] == "standard"], members,
                        reference_laws)
    md += ["### Success rate (track kept)", "", mean_table(std, "policy", "conditions",
                                                           "success"), "",
           "### By reference family (all conditions), median position RMSE [m]", "",
           table(std, "policy", "trajectory", "position_rmse", ci=False), "",
           "### Other metrics (median over the standard suite)", "",
           "| policy | " + " | ".join(f"{m} [{u}]" for m, u in METRICS.items()) + " |",
           "|---" * (len(METRICS) + 1) + "|"]
    for p in names:
        vals = [median_ci([r[m] for r in std if r["policy"] == p])[0] for m in METRICS]
        md.append(f"| {p} | " + " | ".join(f"{v:.3g}" for v in vals) + " |")
    md += ["", "![metric bars](bars.png)", ""]
    fig_bars(std, names, folder / "bars.png")
    sc = "figure_eight/realistic/large"
    if (names[0], sc) in traces:
        fig_error_log(traces, sc, names, folder / "error_log.png")
        md += ["![error over time](error_log.png)", ""]
    return md


def _caveats_md(folder: Path, rows: Rows, traces: Mapping[Any, Trace], names: Sequence[str],
                suites: Mapping[str, Sequence[Any]], seed: int) -> list[str]:
    """The caveats suite's section (its overlay figure written into ``folder``)."""
    cav = [r for r in rows if r["suite"] == "caveats"]
    if not cav:
        return []
    fig_overlays(traces, [sc.name for sc in suites["caveats"]], names,
                 folder / "caveats.png", seed)
    return ["## Caveats of the notes", "",
            "far_start: large initial error on a figure-eight whose omega_d approaches the "
            "linear design's a; fast_varying: fast figure-eight; stop_and_go: "
            "non-persistent; reverse: v_d < 0; square_corners: a path for point B.", "",
            table(cav, "policy", "scenario", "position_rmse"), "",
            mean_table(cav, "policy", "scenario", "success"), "",
            "![caveat overlays](caveats.png)", ""]


def _robustness_md(folder: Path, rows: Rows, names: Sequence[str],
                   suites: Mapping[str, Sequence[Any]]) -> list[str]:
    """The robustness sweeps' section (its figure written into ``folder``)."""
    rob = [r for r in rows if r["suite"] == "robustness"]
    if not rob:
        return []
    fig_robustness(rob, names, folder / "robustness.png", suites["robustness"])
    return ["## Robustness sweeps (random references), median position RMSE [m]", "",
            "Each column is one level of one sweep, headed by its physical value.", "",
            table(rob, "policy", "scenario", "position_rmse", ci=False,
                  labels={sc.name: robustness_label(sc) for sc in suites["robustness"]}),
            "", "![robustness](robustness.png)", ""]


def write_report(folder: Path, rows: Rows, traces: Mapping[tuple[str, str], Trace],
                 policies: Mapping[str, PolicyFactory], timings: Mapping[str, float],
                 suites: Mapping[str, Sequence[Any]], seed: int, title: str,
                 command: str, posture_rows: Rows = (),
                 posture_policies: Mapping[str, Any] | None = None,
                 frontier_rows: Rows = ()) -> None:
    """Write ``report.md``, figures, ``results.csv`` (tracking), ``posture_results.csv``
    and ``config.json`` into ``folder``; ``frontier_rows`` are extra points of the
    frontier only (the agents' ONNX exports).

    ``results.csv`` has one row per episode of every policy, each training run its
    own; the tables and figures show one row per policy group
    (:func:`~wmr_gym.evaluation.harness.policy_group`): the runs of one algorithm
    over its seeds, pooled (a trace figure shows its first run)."""
    runs = list(policies)
    run_rows = rows
    members = policy_groups(runs)
    names = list(members)
    first = {g: m[0] for g, m in members.items()}
    rows = [{**r, "policy": policy_group(r["policy"])} for r in run_rows]
    traces = {(policy_group(n), sc): t for (n, sc), t in traces.items()
              if first[policy_group(n)] == n}
    agents = [n for n in names if not is_law(n)]
    baselines = [n for n in names if is_law(n)]
    # the reference of every comparison: every law, default and tuned gains (the headline's
    # best law, wmr_gym.evaluation.headline), the open loop excluded
    reference_laws = [b for b in baselines if is_reference_law(b)]
    if run_rows:
        with open(folder / "results.csv", "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(run_rows[0]))
            writer.writeheader()
            writer.writerows(run_rows)
    posture_policies = dict(posture_policies or {})
    config = {
        "seed": seed, "command": command,
        "policies": {n: _describe(n, f) for n, f in policies.items()},
        "posture_policies": {n: _describe(n, f) for n, f in posture_policies.items()},
        "suites": {s: [sc.to_dict() for sc in scs] for s, scs in suites.items()},
        "versions": software_versions(),
        "metrics": METRICS, "timings_s": dict(timings),
    }
    (folder / "config.json").write_text(json.dumps(config, indent=1, default=str))
    std_rows = [r for r in run_rows if r["suite"] == "standard"]
    top = headline(std_rows) if std_rows else []
    md: list[str] = [f"# {title}", ""]
    if top:
        md += ["## Headline (standard suite)", "", *headline_lines(top), "",
               *headline_table(top), "",
               "The median tables below are descriptive; the verdicts are the headline's "
               "(`wmr_gym.evaluation.headline`).", ""]
    md += _holdout_md(run_rows, suites)
    md += _provenance_md(command, seed, timings)
    if agents:
        md += ["Agents (SB3, observation normalized with their saved VecNormalize "
               "statistics): " + ", ".join(
                   f"`{a}` ({_describe(first[a], policies[first[a]])['agent']}"
                   + (f" and {len(members[a]) - 1} more seeds, pooled" if len(members[a]) > 1
                      else "") + ")" for a in agents) + ".", ""]
    md += _standard_md(folder, rows, run_rows, traces, names, members, reference_laws,
                       suites)
    md += frontier_md(folder, [*run_rows, *frontier_rows])
    md += control_md(run_rows, top)
    md += _caveats_md(folder, rows, traces, names, suites, seed)
    md += _robustness_md(folder, rows, names, suites)
    md += _tuning_md(folder)
    if posture_rows:
        md += posture_section(folder, posture_rows, posture_policies, suites["posture"], seed)
    shown = first[agents[0]] if agents else ("nonlinear" if "nonlinear" in names else names[0])
    animation(folder / "episode.gif", policies[shown],
              getattr(policies[shown], "env_kwargs", None))
    md += ["## One episode", "", f"`{shown}`, figure-eight, realistic, large "
           "initial error:", "", "![episode](episode.gif)", ""]
    (folder / "report.md").write_text("\n".join(md))


def _check_tuned_gains(tuned_rows: Mapping[str, PolicyFactory],
                       scenarios: Mapping[str, list[Scenario]]) -> None:
    """Before any work: the gains file is valid and has every tuned law's gains for
    every preset the tracking suites use (the error names file, preset, law, gain)."""
    presets = {tuned_preset(sc) for scs in scenarios.values() for sc in scs
               if task_of(sc) is not POSTURE_TASK}
    for row in tuned_rows:
        for preset in sorted(presets):
            tuned_gains(BASELINES[row.removesuffix(TUNED_SUFFIX)].name, preset)


def resolve_inputs(suites: Sequence[str], baselines: Sequence[str],
                   agent_dirs: Sequence[str | Path] = (), model: str = "best_model",
                   tuned: bool = True
                   ) -> tuple[dict[str, PolicyFactory], dict[str, list[Scenario]]]:
    """Policies (baselines, with ``tuned`` also their tuned-gain rows where
    ``wmr_gym/data/tuned_gains.json`` has them, then agents loaded from
    ``agent_dirs``) and suites by name.

    Everything is checked before any work starts.

    Raises
    ------
    ValueError
        On an unknown suite or baseline, or two policies with one name.
    FileNotFoundError
        On a missing agent directory or model file.
    """
    scenarios = {s: get_suite(s) for s in suites}
    policies: dict[str, PolicyFactory] = dict(baseline_factories(baselines))
    if tuned and TUNED_GAINS.is_file():  # default and tuned rows side by side
        tuned_rows = baseline_factories(baselines, tuned=True)
        _check_tuned_gains(tuned_rows, scenarios)
        policies.update(tuned_rows)
    if agent_dirs:
        from wmr_gym.controllers.agent import load_agent

        for d in agent_dirs:
            agent = load_agent(d, model)
            if agent.name in policies:
                raise ValueError(f"agent name {agent.name!r} is taken; rename its directory")
            policies[agent.name] = agent
    return policies, scenarios


def generate_report(policies: Mapping[str, PolicyFactory], suites: Mapping[str, Sequence[Scenario]],
                    out: str | Path, seed: int = 0, progress: bool = True,
                    title: str = "Evaluation report", command: str = "", workers: int = 1,
                    frontier_policies: Mapping[str, PolicyFactory] | None = None
                    ) -> dict[str, float]:
    """Run every suite for every policy and write the report into ``out``; the suites'
    scenarios in ``workers`` processes (:func:`~wmr_gym.evaluation.harness.run_suite`).
    ``frontier_policies`` (e.g. the agents' ONNX exports) run the standard suite for
    the accuracy-compute frontier only: their rows go into no results table.

    ``out`` must be new, empty or a report that this function wrote (checked
    before any work, see :func:`wmr_gym.core.outputs.check_output_dir`); the old
    report is replaced atomically and survives any failure of the new run.

    Returns
    -------
    dict
        Wall time [s] of each suite.
    """
    check_integer("generate_report", "workers", workers, 1, 1024)  # before any work
    out = check_output_dir(out, REPORT_KIND)
    tasks = {task.name: task for task in (task_of(scs[0]) for scs in suites.values() if scs)}
    # each suite runs on its task (wmr_gym.evaluation.runner.TASKS) with the task's own
    # policies (the posture laws) and the given ones that act on it; a task's own MPC row
    # runs where the given policies name MPC too (``--policies nmpc``: MPC on every task)
    by_task = {name: {**{n: f for n, f in task.default_policies().items()
                         if not is_predictive(n) or n in policies},
                      **{n: f for n, f in policies.items() if _env_id(f) == task.env_id}}
               for name, task in tasks.items()}
    tracking = {n: f for n, f in policies.items() if _env_id(f) == ENV_ID}
    timings: dict[str, float] = {}
    rows_of: dict[str, list[dict[str, Any]]] = {}
    traces: dict[tuple[str, str], Trace] = {}
    for name, scenarios in suites.items():
        t0 = time.perf_counter()
        task = task_of(scenarios[0])
        rows, tr = run_suite(by_task[task.name], scenarios, seed, suite=name,
                             progress=progress, workers=workers)
        rows_of.setdefault(task.name, []).extend(rows)
        if task is TRACKING_TASK:
            traces.update(tr)
        timings[name] = time.perf_counter() - t0
    frontier_rows: list[dict[str, Any]] = []
    if frontier_policies and "standard" in suites:
        t0 = time.perf_counter()
        frontier_rows = run_suite(frontier_policies, suites["standard"], seed,
                                  suite="standard", progress=progress, workers=workers)[0]
        timings["frontier (ONNX)"] = time.perf_counter() - t0
    replace_output_dir(out, REPORT_KIND, lambda folder: write_report(
        folder, rows_of.get(TRACKING_TASK.name, []), traces, tracking, timings, suites, seed,
        title, command, rows_of.get(POSTURE_TASK.name, []),
        by_task.get(POSTURE_TASK.name, {}), frontier_rows))
    return timings


def _env_id(factory: Any) -> str:
    """The task a policy acts on: an agent's ``env_id``, tracking for the baselines."""
    return str(getattr(factory, "env_id", ENV_ID))
