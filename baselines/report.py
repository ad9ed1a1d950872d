"""Run the benchmark suites for the analytical baselines and write the report.

    .venv/bin/python baselines/report.py [--suites standard caveats robustness]
                                         [--policies ...] [--out baselines/report]

Writes ``report.md`` (tables), PNG figures, ``episode.gif`` (one animated
episode), ``results.csv`` (one row per episode) and ``config.json`` (the exact
scenarios, gains and versions) into ``--out``. The report is written into a
temporary folder and moved into place at the end, so an interrupted run
leaves no half-written report.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import shutil
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import wmr_gym  # noqa: E402
from wmr_gym.controllers import BASELINES  # noqa: E402
from wmr_gym.evaluation import (  # noqa: E402
    METRICS,
    SUITES,
    baseline_factories,
    get_suite,
    median_ci,
    run_suite,
)

HERE = Path(__file__).resolve().parent


def _grid(rows, row_key, col_key, metric):
    """Cells ``(row, col) -> values``, row and column keys in first-seen order,
    and the Markdown header of the table."""
    cells = defaultdict(list)
    for r in rows:
        cells[(r[row_key], r[col_key])].append(r[metric])
    rks = list(dict.fromkeys(r[row_key] for r in rows))
    cks = list(dict.fromkeys(r[col_key] for r in rows))
    header = ["| " + row_key + " | " + " | ".join(cks) + " |", "|---" * (len(cks) + 1) + "|"]
    return cells, rks, cks, header


def table(rows, row_key, col_key, metric, fmt="{:.3f}", ci=True):
    cells, rks, cks, lines = _grid(rows, row_key, col_key, metric)
    for rk in rks:
        vals = []
        for ck in cks:
            med, lo, hi = median_ci(cells[(rk, ck)])
            vals.append(fmt.format(med) + (f" [{fmt.format(lo)}, {fmt.format(hi)}]" if ci else ""))
        lines.append(f"| {rk} | " + " | ".join(vals) + " |")
    return "\n".join(lines)


def mean_table(rows, row_key, col_key, metric):
    cells, rks, cks, lines = _grid(rows, row_key, col_key, metric)
    for rk in rks:
        lines.append(f"| {rk} | " + " | ".join(f"{100 * np.mean(cells[(rk, ck)]):.0f}%"
                                                for ck in cks) + " |")
    return "\n".join(lines)


def _finish(fig, axes, ylabel, legend_size, path):
    """Label the first panel, add its legend, save the figure and close it."""
    first = np.atleast_1d(axes)[0]
    first.set_ylabel(ylabel)
    first.legend(fontsize=legend_size)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def fig_overlays(traces, scenarios, policies, path):
    fig, axes = plt.subplots(1, len(scenarios), figsize=(4 * len(scenarios), 4))
    for ax, sc in zip(np.atleast_1d(axes), scenarios, strict=True):
        ref = traces[(policies[0], sc)].reference
        ax.plot(ref[:, 0], ref[:, 1], "k--", lw=1.5, label="reference")
        for p in policies:
            tr = traces[(p, sc)]
            ax.plot(tr.pose[:, 0], tr.pose[:, 1], lw=1, label=p)
        ax.set_title(sc)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
    _finish(fig, axes, "y [m]", 7, path)


def fig_error_log(traces, sc, policies, path):
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for p in policies:
        tr = traces[(p, sc)]
        ax.semilogy(tr.dt * np.arange(len(tr.position_error)),
                    np.maximum(tr.position_error, 1e-6), label=p)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("position error [m]")
    ax.set_title(sc)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def fig_bars(rows, policies, path):
    conds = ["ideal", "realistic", "harsh"]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    width = 0.8 / len(policies)
    for j, p in enumerate(policies):
        meds = [median_ci([r["position_rmse"] for r in rows if r["policy"] == p
                           and r["conditions"] == c])[0] for c in conds]
        ax.bar(np.arange(3) + j * width, meds, width, label=p)
    ax.set_xticks(np.arange(3) + 0.4 - width / 2, conds)
    ax.set_yscale("log")
    ax.set_ylabel("median position RMSE [m]")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def fig_robustness(rows, policies, path):
    sweeps = list(dict.fromkeys(r["scenario"].split("/")[0] for r in rows))
    fig, axes = plt.subplots(1, len(sweeps), figsize=(3.2 * len(sweeps), 3), sharey=True)
    for ax, sw in zip(np.atleast_1d(axes), sweeps, strict=True):
        for p in policies:
            levels = sorted({int(r["scenario"].split("/")[1]) for r in rows
                             if r["scenario"].startswith(sw + "/")})
            meds = [median_ci([r["position_rmse"] for r in rows if r["policy"] == p
                               and r["scenario"] == f"{sw}/{lv}"])[0] for lv in levels]
            ax.semilogy(levels, meds, "o-", label=p)
        ax.set_title(sw)
        ax.set_xlabel("level (0 = none)")
    _finish(fig, axes, "median position RMSE [m]", 6, path)


def animation(path, policy="nonlinear"):
    from matplotlib.animation import FuncAnimation, PillowWriter

    env = wmr_gym.UnicycleTrackingEnv(trajectory="figure_eight", conditions="realistic",
                                      initial_error="large", render_mode="rgb_array")
    ctrl = BASELINES[policy].for_env(env)
    obs, _ = env.reset(seed=1)
    frames = [env.render()]
    for k in range(env.sim.n_steps):
        obs, _, term, trunc, _ = env.step(ctrl.predict(obs)[0])
        if k % 4 == 0:
            frames.append(env.render())
        if term or trunc:
            break
    fig = plt.figure(figsize=(4.8, 4.8), dpi=60)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.axis("off")
    im = ax.imshow(frames[0])
    anim = FuncAnimation(fig, lambda i: im.set_data(frames[i]), frames=len(frames))
    anim.save(path, writer=PillowWriter(fps=10))
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--suites", nargs="+", default=["standard", "caveats", "robustness"])
    parser.add_argument("--policies", nargs="+", default=list(BASELINES))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=HERE / "report")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    # validate everything before any work starts
    for s in args.suites:
        if s not in SUITES:
            parser.error(f"unknown suite {s!r}; choose from {sorted(SUITES)}")
    try:
        policies = baseline_factories(args.policies)
    except ValueError as exc:
        parser.error(str(exc))
    suites = {s: get_suite(s) for s in args.suites}

    out = args.out.resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".report-", dir=out.parent))
    try:
        timings, all_rows, traces = {}, [], {}
        for name, scenarios in suites.items():
            t0 = time.perf_counter()
            rows, tr = run_suite(policies, scenarios, args.seed, suite=name,
                                 progress=not args.no_progress)
            timings[name] = time.perf_counter() - t0
            all_rows += rows
            traces.update(tr)
        names = list(policies)
        write_report(tmp, all_rows, traces, names, timings, suites, args)
        if out.exists():
            shutil.rmtree(out)
        os.replace(tmp, out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    print(f"report written to {out}/report.md ({sum(timings.values()):.1f} s of suites)")
    return 0


def write_report(folder, rows, traces, names, timings, suites, args):
    with open(folder / "results.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    config = {
        "seed": args.seed, "policies": {n: BASELINES[n].__name__ for n in names},
        "suites": {s: [sc.to_dict() for sc in scs] for s, scs in suites.items()},
        "versions": {"wmr_gym": wmr_gym.__version__, "python": platform.python_version(),
                     "numpy": np.__version__},
        "metrics": METRICS, "timings_s": timings,
    }
    (folder / "config.json").write_text(json.dumps(config, indent=1, default=str))
    md = ["# Baseline evaluation report", "",
          f"Generated by `python baselines/report.py` (seed {args.seed}) on "
          f"a {os.cpu_count()}-core machine, Python "
          f"{platform.python_version()}. Every policy sees the same seeds: the same "
          "initial poses, references, slip factors and noise.", "",
          "Suite run times (measured in this run): " + ", ".join(
              f"{k} {v:.1f} s" for k, v in timings.items()) + ".", ""]
    std = [r for r in rows if r["suite"] == "standard"]
    if std:
        md += ["## Standard suite: median position RMSE [m] with 95% bootstrap CI", "",
               "Every reference family x ideal/realistic/harsh x small/large initial error, "
               f"{suites['standard'][0].episodes} episodes each. Point B tracks the square "
               "as a path for B (error measured at B).", "",
               table(std, "policy", "conditions", "position_rmse"), "",
               "### Success rate (track kept)", "", mean_table(std, "policy", "conditions",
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
            md += [f"![error over time]({'error_log.png'})", ""]
    cav = [r for r in rows if r["suite"] == "caveats"]
    if cav:
        md += ["## Caveats of the notes", "",
               "far_start: large initial error on a figure-eight whose omega_d approaches the "
               "linear design's a; fast_varying: fast figure-eight; stop_and_go: "
               "non-persistent; reverse: v_d < 0; square_corners: a path for point B.", "",
               table(cav, "policy", "scenario", "position_rmse"), "",
               mean_table(cav, "policy", "scenario", "success"), ""]
        cs = [sc.name for sc in suites["caveats"]]
        fig_overlays(traces, cs, names, folder / "caveats.png")
        md += ["![caveat overlays](caveats.png)", ""]
    rob = [r for r in rows if r["suite"] == "robustness"]
    if rob:
        md += ["## Robustness sweeps (random references), median position RMSE [m]", "",
               table(rob, "policy", "scenario", "position_rmse", ci=False), "",
               "![robustness](robustness.png)", ""]
        fig_robustness(rob, names, folder / "robustness.png")
    animation(folder / "episode.gif")
    md += ["## One episode", "", "Nonlinear controller, figure-eight, realistic, large "
           "initial error:", "", "![episode](episode.gif)", ""]
    (folder / "report.md").write_text("\n".join(md))


if __name__ == "__main__":
    sys.exit(main())
