"""Figures of the evaluation report (matplotlib, Agg backend)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from wmr_gym.evaluation.harness import Trace  # noqa: E402
from wmr_gym.evaluation.metrics import median_ci  # noqa: E402

__all__ = ["CONDITIONS_ORDER", "animation", "fig_bars", "fig_error_log", "fig_overlays",
           "fig_robustness"]

#: Column order of the conditions presets in figures and tables.
CONDITIONS_ORDER = ("ideal", "realistic", "harsh")

Rows = Sequence[Mapping[str, Any]]
Traces = Mapping[tuple[str, str], Trace]


def _finish(fig: Any, axes: Any, ylabel: str, legend_size: int, path: Path) -> None:
    """Label the first panel, add its legend, save the figure and close it."""
    first = np.atleast_1d(axes)[0]
    first.set_ylabel(ylabel)
    first.legend(fontsize=legend_size)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def fig_overlays(traces: Traces, scenarios: Sequence[str], policies: Sequence[str],
                 path: Path) -> None:
    """x-y paths of every policy over the reference, one panel per scenario."""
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


def fig_error_log(traces: Traces, scenario: str, policies: Sequence[str], path: Path) -> None:
    """Position error over time (log scale) of the first episode of ``scenario``."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for p in policies:
        tr = traces[(p, scenario)]
        ax.semilogy(tr.dt * np.arange(len(tr.position_error)),
                    np.maximum(tr.position_error, 1e-6), label=p)
    ax.set_xlabel("t [s]")
    ax.set_title(scenario)
    _finish(fig, ax, "position error [m]", 7, path)


def fig_bars(rows: Rows, policies: Sequence[str], path: Path) -> None:
    """Median position RMSE per policy and conditions preset (log scale)."""
    fig, ax = plt.subplots(figsize=(7, 3.5))
    width = 0.8 / len(policies)
    n = len(CONDITIONS_ORDER)
    for j, p in enumerate(policies):
        meds = [median_ci([r["position_rmse"] for r in rows if r["policy"] == p
                           and r["conditions"] == c])[0] for c in CONDITIONS_ORDER]
        ax.bar(np.arange(n) + j * width, meds, width, label=p)
    ax.set_xticks(np.arange(n) + 0.4 - width / 2, CONDITIONS_ORDER)
    ax.set_yscale("log")
    _finish(fig, ax, "median position RMSE [m]", 7, path)


def fig_robustness(rows: Rows, policies: Sequence[str], path: Path) -> None:
    """Median position RMSE against the level of each robustness sweep."""
    sweeps = list(dict.fromkeys(r["scenario"].split("/")[0] for r in rows))
    fig, axes = plt.subplots(1, len(sweeps), figsize=(3.2 * len(sweeps), 3), sharey=True)
    for ax, sw in zip(np.atleast_1d(axes), sweeps, strict=True):
        levels = sorted({int(r["scenario"].split("/")[1]) for r in rows
                         if r["scenario"].startswith(sw + "/")})
        for p in policies:
            meds = [median_ci([r["position_rmse"] for r in rows if r["policy"] == p
                               and r["scenario"] == f"{sw}/{lv}"])[0] for lv in levels]
            ax.semilogy(levels, meds, "o-", label=p)
        ax.set_title(sw)
        ax.set_xlabel("level (0 = none)")
    _finish(fig, axes, "median position RMSE [m]", 6, path)


def animation(path: Path, policy: Any, env_kwargs: Mapping[str, Any] | None = None,
              seed: int = 1) -> None:
    """GIF of one episode: figure-eight, realistic, large initial error.

    ``policy`` is a harness factory (``policy(env, scenario)`` gives an
    object with ``predict``); ``env_kwargs`` adds the policy's env options.
    """
    from matplotlib.animation import FuncAnimation, PillowWriter

    from wmr_gym.env import UnicycleTrackingEnv

    env = UnicycleTrackingEnv(trajectory="figure_eight", conditions="realistic",
                              initial_error="large", render_mode="rgb_array",
                              **dict(env_kwargs or {}))
    ctrl = policy(env, None)
    obs, _ = env.reset(seed=seed)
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
