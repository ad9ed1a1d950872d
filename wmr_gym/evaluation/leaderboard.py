"""A leaderboard page generated from committed results (``wmr-gym leaderboard``).

Reads the report folders given (each with ``results.csv`` and ``config.json``),
takes every policy's standard-suite episodes, and writes a Markdown table of
policies x conditions presets in the headline's statistic: the IQM of the position
RMSE with its 95 % stratified bootstrap CI, its ratio to the best law, and the
success rate, ranked by the harsh IQM, with the commit and the command that
produced each row. A policy in several reports is
listed from the first report that holds it.
"""

from __future__ import annotations

import subprocess
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wmr_gym.core.outputs import portable_path
from wmr_gym.core.package_data import AGENTS_REPORT, REFERENCE_REPORT, shown
from wmr_gym.evaluation.compare import read_results, read_results_config
from wmr_gym.evaluation.headline import HEADLINE_STATISTIC, headline
from wmr_gym.evaluation.statistics import strata, stratified_iqm_ci

__all__ = ["leaderboard_markdown", "DEFAULT_REPORTS"]

#: The committed reports the default leaderboard is made from (``baselines/report`` and
#: ``agents/report``, shipped with the package).
DEFAULT_REPORTS = (REFERENCE_REPORT, AGENTS_REPORT)

PRESETS = ("ideal", "realistic", "harsh")


def _commit(path: Path) -> str:
    """The short hash of the last commit that changed ``path`` ('uncommitted' if none)."""
    path = path.resolve()  # the package's data link to the clone's folders
    try:
        out = subprocess.run(["git", "log", "-1", "--format=%h", "--", path.name],
                             cwd=path.parent, capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() or "uncommitted"


def _label(folder: Path) -> str:
    """How a report folder is named on the page: relative to the working folder where
    it lies below it (in a clone, the package's data resolve to ``baselines/report``),
    else as the package names its data (never a machine's absolute path)."""
    real = folder.resolve()
    if real.is_relative_to(Path.cwd().resolve()):
        return portable_path(real)
    return shown(folder)


def _best_laws(rows: Sequence[dict[str, Any]]) -> dict[str, tuple[str, float]]:
    """Per preset, the headline's best law and its IQM (:func:`headline`)."""
    return {e["conditions"]: (e["best_law"], e["law_iqm"][0]) for e in headline(rows)}


def _cell(stats: tuple[tuple[float, float, float], float] | None,
          best: tuple[str, float] | None) -> str:
    """One policy's cell from its ``(IQM CI, share kept)``: IQM [CI], the ratio to the
    best law, the share kept."""
    if stats is None:
        return "–"
    (point, low, high), kept = stats
    ratio = f" (×{point / best[1]:.2f})" if best else ""
    return f"{point:.3f} [{low:.3f}, {high:.3f}]{ratio}, {100 * kept:.0f}%"


def _preset_stats(rows: Sequence[dict[str, Any]], policy: str, preset: str
                  ) -> tuple[tuple[float, float, float], float] | None:
    """``policy``'s IQM with its CI and its share of episodes kept under ``preset``
    (``None``: no episode there)."""
    groups = strata(rows, policy, "position_rmse", {"conditions": preset})
    if not groups:
        return None
    kept = np.mean([r["success"] for r in rows if r["policy"] == policy
                    and r["conditions"] == preset])
    return stratified_iqm_ci(groups), float(kept)


def leaderboard_markdown(reports: Sequence[str | Path], suite: str = "standard") -> str:
    """The leaderboard page of ``reports`` (folders with results.csv and config.json).

    Each cell is the headline's statistic (:mod:`~wmr_gym.evaluation.headline`): the
    IQM of the position RMSE with its 95 % stratified bootstrap CI, its ratio to the
    best law of the first report that holds laws, and the share of episodes kept.
    Training runs are listed one by one (``ppo_s0``, ...), as their rows are.
    """
    entries: dict[str, dict[str, Any]] = {}
    best: dict[str, tuple[str, float]] = {}
    for folder in map(Path, reports):
        results = folder / "results.csv"
        config = read_results_config(folder / "config.json")
        rows = [r for r in read_results(results) if r["suite"] == suite]
        if not best and rows:
            best = _best_laws(rows)
        command = config.get("command", "")
        commit = _commit(results)
        for policy in dict.fromkeys(r["policy"] for r in rows):
            if policy in entries:
                continue
            mine = [r for r in rows if r["policy"] == policy]
            stats = {p: _preset_stats(mine, policy, p) for p in PRESETS}
            entries[policy] = {
                "cells": {p: _cell(stats[p], best.get(p)) for p in PRESETS},
                "harsh": stats["harsh"][0][0] if stats["harsh"] else float("inf"),
                "command": command, "commit": commit, "report": _label(folder)}
    if not entries:
        raise ValueError(f"no {suite}-suite results in {list(map(str, reports))}")
    laws = ", ".join(f"{p}: `{best[p][0]}` {best[p][1]:.3f} m" for p in PRESETS if p in best)
    lines = ["# Leaderboard", "",
             f"{suite.capitalize()} suite (every reference family x small and large initial "
             "errors, 16 episodes each, the same seeds for every policy). Each cell: "
             f"{HEADLINE_STATISTIC}; in brackets the ratio to the best law (×, below 1 is "
             f"better; {laws or 'no law in these results'}); then the share of episodes that "
             "kept the track. Ranked by the harsh IQM (lower is better). Training runs are "
             "listed one by one (the report pools an algorithm's seeds). Generated by "
             "`wmr-gym leaderboard` from the committed results; each row names the commit of "
             "its results and the command that produced them.", "",
             "| rank | policy | " + " | ".join(PRESETS) + " | results (commit) | command |",
             "|---" * (len(PRESETS) + 4) + "|"]
    ranked = sorted(entries.items(), key=lambda item: item[1]["harsh"])
    for k, (policy, e) in enumerate(ranked, start=1):
        lines.append(f"| {k} | `{policy}` | " + " | ".join(e["cells"][p] for p in PRESETS) +
                     f" | `{e['report']}` ({e['commit']}) | `{e['command']}` |")
    return "\n".join(lines) + "\n"
