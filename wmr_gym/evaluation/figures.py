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
           "fig_robustness", "legend_below", "policy_colour", "policy_styles", "save_figure"]

#: Column order of the conditions presets in figures and tables.
CONDITIONS_ORDER = ("ideal", "realistic", "harsh")

Rows = Sequence[Mapping[str, Any]]
Traces = Mapping[tuple[str, str], Trace]


def _palette() -> dict[str, Any]:
    """The fixed colour of every policy name the benchmark ships: the tracking laws the
    dark shades of ``tab20``'s first five pairs, the agents the next four, nonlinear MPC
    black and grey, the posture laws ``tab20b``'s dark shades."""
    from wmr_gym.controllers import BASELINES
    from wmr_gym.evaluation.posture import POSTURE_LAWS

    pairs, posture = plt.get_cmap("tab20").colors, plt.get_cmap("tab20b").colors
    laws = [n for n, law in BASELINES.items() if not law.predictive]
    mpcs = [n for n, law in BASELINES.items() if law.predictive]
    colours = {law: pairs[2 * k] for k, law in enumerate(laws)}
    colours.update({mpc: (0.4 * k, 0.4 * k, 0.4 * k) for k, mpc in enumerate(mpcs)})
    colours.update({agent: pairs[10 + 2 * k]
                    for k, agent in enumerate(("ppo", "sac", "td3", "ppo_posture"))})
    colours.update({law: posture[4 * k % len(posture)] for k, law in enumerate(POSTURE_LAWS)})
    return colours


def policy_colour(policy: str) -> Any:
    """The one colour of ``policy`` in every figure: a tuned law shares its law's hue
    (the lighter shade of the pair); the shipped names have fixed colours
    (:func:`_palette`), any other name one picked by a stable hash of it."""
    from wmr_gym.evaluation.harness import TUNED_SUFFIX

    colours = _palette()
    if policy.endswith(TUNED_SUFFIX) and policy[: -len(TUNED_SUFFIX)] in colours:
        pairs, base = plt.get_cmap("tab20").colors, colours[policy[: -len(TUNED_SUFFIX)]]
        if base in pairs:
            return pairs[pairs.index(base) + 1]
        return tuple(0.5 + 0.5 * c for c in base)  # halfway to white
    if policy in colours:
        return colours[policy]
    digest = int.from_bytes(__import__("hashlib").sha1(policy.encode()).digest()[:4], "big")
    return plt.get_cmap("Dark2").colors[digest % 8]


def policy_styles(policies: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Colour (:func:`policy_colour`, the same in every figure) and line style per
    policy: the analytical laws solid (tuned ones dash-dotted), the agents dashed."""
    from wmr_gym.evaluation.harness import TUNED_SUFFIX, is_law
    from wmr_gym.evaluation.posture import POSTURE_BASELINES

    def style(p: str) -> str:
        if p.endswith(TUNED_SUFFIX):
            return "-."
        return "-" if is_law(p) or p in POSTURE_BASELINES else "--"

    return {p: {"color": policy_colour(p), "linestyle": style(p)} for p in policies}


def save_figure(fig: Any, path: Path) -> None:
    """Write ``fig`` as the report's PNGs are written (90 dpi, tight) and close it."""
    fig.savefig(path, dpi=90, bbox_inches="tight")
    plt.close(fig)


def legend_below(fig: Any, axes: Any, ncol: int) -> None:
    """One legend for the figure, below the panels, where it hides no curve."""
    handles, labels = np.atleast_1d(axes)[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=8, frameon=False,
               bbox_to_anchor=(0.5, -0.02))
    fig.tight_layout(rect=(0, 0.1, 1, 1))


def fig_overlays(traces: Traces, scenarios: Sequence[str], policies: Sequence[str],
                 path: Path, seed: int = 0) -> None:
    """x-y paths of every policy with the reference on top, one panel per
    scenario: the first episode (seed ``seed``), its start marked."""
    styles = policy_styles(policies)
    fig, axes = plt.subplots(1, len(scenarios), figsize=(4 * len(scenarios), 4.3))
    for ax, sc in zip(np.atleast_1d(axes), scenarios, strict=True):
        for p in policies:
            tr = traces[(p, sc)]
            ax.plot(tr.pose[:, 0], tr.pose[:, 1], lw=1.2, label=p, **styles[p])
        ref = traces[(policies[0], sc)].reference
        ax.plot(ref[:, 0], ref[:, 1], color="k", ls=":", lw=1.6, label="reference", zorder=5)
        start = traces[(policies[0], sc)].pose[0]
        ax.plot(start[0], start[1], "o", color="k", ms=6, mfc="white", zorder=6,
                label="robot start")
        ax.plot(ref[0, 0], ref[0, 1], "s", color="k", ms=5, zorder=6, label="reference start")
        ax.set_title(f"{sc} (episode 0, seed {seed})", fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
    np.atleast_1d(axes)[0].set_ylabel("y [m]")
    legend_below(fig, axes, min(len(policies) + 3, 8))
    save_figure(fig, path)


def fig_error_log(traces: Traces, scenario: str, policies: Sequence[str], path: Path) -> None:
    """Position error over time (log scale) of the first episode of ``scenario``."""
    styles = policy_styles(policies)
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    for p in policies:
        tr = traces[(p, scenario)]
        ax.semilogy(tr.dt * np.arange(len(tr.position_error)),
                    np.maximum(tr.position_error, 1e-6), label=p, lw=1.2, **styles[p])
    ax.set_xlabel("t [s]")
    ax.set_ylabel("position error [m]")
    ax.set_title(f"{scenario} (episode 0)", fontsize=9)
    legend_below(fig, ax, min(len(policies), 6))
    save_figure(fig, path)


def fig_bars(rows: Rows, policies: Sequence[str], path: Path) -> None:
    """Median position RMSE per policy and conditions preset with its 95%
    bootstrap CI, as dots and whiskers (a log axis: dots, not bars)."""
    styles = policy_styles(policies)
    fig, ax = plt.subplots(figsize=(7.5, 4))
    n = len(CONDITIONS_ORDER)
    width = 0.8 / len(policies)
    for j, p in enumerate(policies):
        stats = [median_ci([r["position_rmse"] for r in rows if r["policy"] == p
                            and r["conditions"] == c]) for c in CONDITIONS_ORDER]
        med = np.array([st[0] for st in stats])
        err = np.array([[st[0] - st[1] for st in stats], [st[2] - st[0] for st in stats]])
        x = np.arange(n) - 0.4 + (j + 0.5) * width
        ax.errorbar(x, med, yerr=err, fmt="o", ms=5, capsize=3, color=styles[p]["color"],
                    mfc="white" if styles[p]["linestyle"] == "--" else styles[p]["color"],
                    label=p)
    ax.set_xticks(np.arange(n), CONDITIONS_ORDER)
    for k in range(1, n):
        ax.axvline(k - 0.5, color="0.85", lw=0.8)
    ax.set_yscale("log")
    ax.set_ylabel("median position RMSE [m]\n(95% bootstrap CI)")
    ax.grid(axis="y", which="both", color="0.93")
    legend_below(fig, ax, min(len(policies), 6))
    save_figure(fig, path)


def fig_robustness(rows: Rows, policies: Sequence[str], path: Path,
                   scenarios: Sequence[Any]) -> None:
    """Median position RMSE against the physical value of each robustness sweep
    (noise in m and rad, delay in ms, lag in s, slip in %, initial error in m)."""
    from wmr_gym.evaluation.scenarios import robustness_axis

    styles = policy_styles(policies)
    axes_of = {sc.name: robustness_axis(sc) for sc in scenarios}
    sweeps = list(dict.fromkeys(v[0] for v in axes_of.values()))
    fig, axes = plt.subplots(1, len(sweeps), figsize=(3.3 * len(sweeps), 3.4), sharey=True)
    for ax, sw in zip(np.atleast_1d(axes), sweeps, strict=True):
        names = [n for n, v in axes_of.items() if v[0] == sw]
        xs = [axes_of[n][2] for n in names]
        for p in policies:
            meds = [median_ci([r["position_rmse"] for r in rows if r["policy"] == p
                               and r["scenario"] == n])[0] for n in names]
            ax.semilogy(xs, meds, marker="o", ms=4, label=p, lw=1.2, **styles[p])
        ax.set_xlabel(axes_of[names[0]][1], fontsize=8)
        ax.grid(which="both", color="0.93")
    np.atleast_1d(axes)[0].set_ylabel("median position RMSE [m]")
    legend_below(fig, axes, min(len(policies), 8))
    save_figure(fig, path)


#: The episode GIF's width and height [px].
GIF_SIZE = 288


def write_gif(path: Path, frames: Sequence[np.ndarray], fps: float, size: int) -> None:
    """Frames ``(H, W, 3)`` ``uint8`` to a looping GIF of ``size`` x ``size`` px at
    ``fps`` frames per second (Pillow, which matplotlib depends on)."""
    from PIL import Image

    images = [Image.fromarray(f).resize((size, size), Image.Resampling.LANCZOS)
              for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:],
                   duration=round(1000 / fps), loop=0)


def animation(path: Path, policy: Any, env_kwargs: Mapping[str, Any] | None = None,
              seed: int = 1) -> None:
    """GIF of one episode: figure-eight, realistic, large initial error.

    ``policy`` is a harness factory (``policy(env, scenario)`` gives an
    object with ``predict``); ``env_kwargs`` adds the policy's env options.
    """
    from wmr_gym.envs.env import UnicycleTrackingEnv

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
    write_gif(path, frames, fps=10, size=GIF_SIZE)
