"""Training sweeps on Ray Tune: training seeds and an RL hyperparameter search.

Every trial is one :func:`~wmr_gym.sb3.training.train` run on one core
(torch and the step kernel single-threaded), in a run directory of its own
under ``runs_dir``: ``<algo>_s<seed>`` for a seed, ``<algo>_hp_<trial id>`` for a
hyperparameter trial. :func:`sweep_seeds` trains each algorithm over its seeds
(a grid); :func:`sweep_hyperparams` searches :data:`HYPERPARAM_SPACES` with
Optuna (TPE). Both write one tidy table, ``out/<name>.csv``, one row per run.

Ray starts a local instance by default (``address=None``) or joins a cluster
(``"auto"``, ``"ray://head:10001"``). An interrupted sweep resumes: Ray Tune
restores the experiment from ``out/ray``, a finished run directory is read
back instead of trained again (a sweep whose runs are all finished is read back
without starting Ray), and a run that stopped part way continues from its latest
checkpoint (with its wall-clock budget counted afresh).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import re
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TypedDict

from wmr_gym.core.outputs import atomic_write_text, portable_path
from wmr_gym.core.validation import check_integer, require
from wmr_gym.sweeps.gains import check_sweep_settings, fit_or_resume, init_ray

__all__ = ["HYPERPARAM_SPACES", "RunSpec", "check_table", "sweep_hyperparams", "sweep_seeds",
           "train_run"]

#: Search space of :func:`sweep_hyperparams` per algorithm: ``(low, high, log scale)``.
#: A learning rate is the initial value of a linear schedule for PPO.
HYPERPARAM_SPACES: Mapping[str, Mapping[str, tuple[float, float, bool]]] = {
    "ppo": {"learning_rate": (1e-4, 1e-3, True), "gamma": (0.95, 0.995, False),
            "clip_range": (0.1, 0.3, False), "log_std_init": (-2.5, -0.5, False)},
    "sac": {"learning_rate": (1e-4, 2e-3, True), "gamma": (0.95, 0.995, False),
            "tau": (0.005, 0.05, True)},
    "td3": {"learning_rate": (1e-4, 2e-3, True), "gamma": (0.95, 0.995, False),
            "noise_std": (0.05, 0.3, False)},
}

#: Columns of a sweep's table, in order (the hyperparameters follow).
COLUMNS = ("algo", "seed", "run", "best_held_out_score", "final_held_out_score",
           "trained_timesteps", "train_seconds", "steps_per_second", "status")


def _hyperparam_entry(algo: str, values: Mapping[str, float], raw: Mapping[str, Any]
                      ) -> dict[str, Any]:
    """File entries for sampled hyperparameters (``log_std_init`` goes into
    ``policy_kwargs``, a PPO learning rate into a linear schedule)."""
    entry: dict[str, Any] = {}
    for key, value in values.items():
        if key == "log_std_init":
            kwargs = str(raw.get("policy_kwargs", "dict()"))
            if "log_std_init" in kwargs:
                kwargs = re.sub(r"log_std_init=[-+0-9.e]+", f"log_std_init={value:.4g}", kwargs)
            else:
                kwargs = kwargs.replace("dict(", f"dict(log_std_init={value:.4g}, ", 1)
            entry["policy_kwargs"] = kwargs
        elif key == "learning_rate" and algo == "ppo":
            entry[key] = f"lin_{value:.4g}"
        else:
            entry[key] = float(value)
    return entry


class RunSpec(TypedDict, total=False):  # a plain dict: Ray stores it in its configs
    """One training run of a sweep: ``algo``, ``seed``, ``run`` (its directory),
    ``conf`` (hyperparameter file, absolute), ``source`` (the same as the driver's
    working directory names it, for ``config.json``: Ray runs a trial in a folder of
    its own), ``minutes`` (wall-clock budget), ``overrides`` (file entries),
    ``conditions``, ``env_id``, ``command``; optionally
    ``eval_freq``, ``eval_first`` and ``eval_episodes`` of the held-out evaluation
    and ``time_to_beat`` (:data:`EVALUATION_OPTIONS`)."""

    algo: str
    seed: int
    run: str
    conf: str
    source: str
    minutes: float | None
    overrides: dict[str, Any]
    conditions: Any
    env_id: str
    command: str
    eval_freq: int
    eval_first: int
    eval_episodes: int
    time_to_beat: bool


#: The keys of a sweep's ``evaluation`` mapping: :func:`~wmr_gym.sb3.training.train`'s
#: ``eval_freq`` and ``eval_first`` [env steps: the gaps double from the first up to the
#: frequency], ``eval_episodes`` and ``time_to_beat`` (the laws' reference run, about
#: 10 s a preset, for the time-to-beat figures).
EVALUATION_OPTIONS = ("eval_freq", "eval_first", "eval_episodes", "time_to_beat")


def _evaluation(evaluation: Mapping[str, Any] | None) -> dict[str, Any]:
    """A sweep's ``evaluation`` mapping, checked: known keys, whole positive numbers,
    ``time_to_beat`` a bool."""
    options = dict(evaluation or {})
    unknown = sorted(set(options) - set(EVALUATION_OPTIONS))
    if unknown:
        raise ValueError(f"evaluation: unknown keys {unknown}; known: {list(EVALUATION_OPTIONS)}")
    for key in ("eval_freq", "eval_first", "eval_episodes"):
        check_integer("evaluation", key, options.get(key, 1), 1, sys.maxsize)
    beat = options.get("time_to_beat", True)
    require(isinstance(beat, bool), "evaluation", "time_to_beat",
            f"must be True or False, got {beat!r}")
    return options


def _finished(run: Path) -> dict[str, Any] | None:
    """The ``config.json`` content of the finished run in ``run``, with ``status``
    ``"finished before"`` (``None`` if the run is missing or unfinished)."""
    config = run / "config.json"
    if not config.is_file():
        return None
    data = json.loads(config.read_text())
    return {**data, "status": "finished before"} if "train_seconds" in data else None


def _latest_checkpoint(run: Path) -> Path | None:
    checkpoints = sorted((run / "checkpoints").glob("rl_model_*_steps.zip"),
                         key=lambda p: int(p.stem.split("_")[2]))
    return checkpoints[-1] if checkpoints else None


def train_run(spec: Mapping[str, Any], progress_bar: bool = False) -> dict[str, Any]:
    """Train one run of a sweep (or read it back if its directory holds a finished run).

    Returns the run's ``config.json`` content, with ``status`` ``"trained"``,
    ``"resumed"`` or ``"finished before"``.
    """
    from wmr_gym.sb3.hyperparams import override_entry, read_hyperparams
    from wmr_gym.sb3.training import train

    run = Path(spec["run"])
    done = _finished(run)
    if done is not None:
        return done
    resume = _latest_checkpoint(run) if run.is_dir() and any(run.iterdir()) else None
    if run.is_dir() and any(run.iterdir()) and resume is None:
        # nothing to continue from: the run died before its first checkpoint
        raise ValueError(f"run: {run} holds an unfinished run without checkpoints; remove it "
                         f"to train that run again")
    base = read_hyperparams(spec["conf"], spec["env_id"])
    training = override_entry(base.raw, spec.get("overrides") or {},
                              conditions=spec.get("conditions"))
    minutes = spec.get("minutes")
    config = train(spec["algo"], training, run, seed=int(spec["seed"]), resume=resume,
                   max_seconds=60.0 * minutes if minutes else None, progress_bar=progress_bar,
                   verbose=0, tensorboard=False, command=spec.get("command", ""),
                   eval_freq=spec.get("eval_freq"), eval_first=spec.get("eval_first"),
                   eval_episodes=spec.get("eval_episodes", 8),
                   source=spec.get("source") or portable_path(spec["conf"]),
                   env_id=spec["env_id"], time_to_beat=spec.get("time_to_beat", True))
    return {**config, "status": "resumed" if resume else "trained"}


def _trial(config: dict[str, Any]) -> dict[str, Any]:  # runs in a Ray worker
    import torch

    import wmr_gym
    from wmr_gym import set_threads

    set_threads(1)  # one core per trial: Ray runs the trials side by side
    torch.set_num_threads(1)
    spec = RunSpec(**config["run_spec"])
    if "hyperparams" in config:  # a search trial: the sampled values
        from ray import tune

        trial = tune.get_context().get_trial_id()
        spec["run"] = str(Path(spec["run"]) / f"{spec['algo']}_hp_{trial}")
        spec["overrides"] = {**spec.get("overrides", {}), **_hyperparam_entry(
            spec["algo"], config["hyperparams"], _raw_entry(spec))}
    return {**_run_metrics(train_run(spec), spec["run"]),
            "package": os.path.dirname(wmr_gym.__file__)}


def _run_metrics(result: Mapping[str, Any], run: str) -> dict[str, Any]:
    """What a trial reports of its run: :func:`train_run`'s ``result`` in the table's
    terms (:data:`COLUMNS`)."""
    final = result.get("final_held_out") or {}
    return {"best_held_out_score": float(result["best_held_out_score"]),
            "final_held_out_score": float(final.get("score", float("nan"))),
            "trained_timesteps": int(result["trained_timesteps"]),
            "train_seconds": float(result["train_seconds"]),
            "steps_per_second": float(result["steps_per_second"]),
            "status": result["status"], "run": run}


def _raw_entry(spec: Mapping[str, Any]) -> dict[str, Any]:
    from wmr_gym.sb3.hyperparams import read_hyperparams

    return dict(read_hyperparams(spec["conf"], spec["env_id"]).raw)


def check_table(path: Path) -> None:
    """Before any work: a sweep's table at ``path`` must be new or one a sweep wrote
    (its header starts with :data:`COLUMNS`); a file of the user's is never
    overwritten (``ValueError`` naming it)."""
    if not path.exists():
        return
    try:
        with path.open(newline="") as fh:
            ours = path.is_file() and fh.readline().startswith(",".join(COLUMNS))
    except (OSError, UnicodeDecodeError):
        ours = False
    if not ours:
        raise ValueError(f"--out: {path} is not a table of `wmr-gym sweep`; not overwritten, "
                         "choose another --out")


def _write_table(rows: Sequence[Mapping[str, Any]], path: Path) -> None:
    extra = sorted({k for r in rows for k in r} - set(COLUMNS))
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=[*COLUMNS, *extra], lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(path, buffer.getvalue())


def _check(algos: Sequence[str], conf: Mapping[str, Path], runs_dir: Path) -> None:
    from wmr_gym.controllers.agent import ALGORITHMS

    unknown = sorted(set(algos) - set(ALGORITHMS))
    if unknown:
        raise ValueError(f"algos: unknown {unknown}; choose from {ALGORITHMS}")
    for algo in algos:
        if not Path(conf[algo]).is_file():
            raise ValueError(f"conf: no hyperparameter file for {algo} at {conf[algo]}")
    if runs_dir.exists() and not runs_dir.is_dir():
        raise ValueError(f"runs_dir: {runs_dir} is a file")


def sweep_seeds(runs: Mapping[str, Sequence[int]], minutes: Mapping[str, float | None],
                conf: Mapping[str, Path], runs_dir: Path, out: Path, *,
                conditions: Any = None, env_id: str | None = None,
                overrides: Mapping[str, Mapping[str, Any]] | None = None,
                address: str | None = None, command: str = "", name: str = "seeds",
                evaluation: Mapping[str, Any] | None = None) -> list[dict[str, Any]]:
    """Train every algorithm of ``runs`` over its seeds, one Ray trial per run.

    Parameters
    ----------
    runs : mapping of str to sequence of int
        Seeds per algorithm, e.g. ``{"ppo": range(5), "sac": range(3)}``; the
        trials start in this order.
    minutes : mapping of str to float or None
        Wall-clock budget of each algorithm's runs [min] (``None``: the file's
        ``n_timesteps`` alone).
    conf : mapping of str to Path
        Hyperparameter file per algorithm.
    runs_dir : Path
        Parent of the run directories (``<algo>_s<seed>``).
    out : Path
        Where the table (``<name>.csv``) and the Ray experiment (``ray/``) go.
    conditions, env_id, overrides
        The training preset(s), the task (default tracking) and file entries
        that replace each algorithm's.
    address : str, optional
        Ray cluster to join (default: start a local instance with every core).
    command, name : str
        The command line recorded in each run's ``config.json``; the sweep's name
        (its table ``<name>.csv``, its experiment ``ray/<name>``).
    evaluation : mapping, optional
        ``eval_freq``, ``eval_first`` [env steps], ``eval_episodes`` and
        ``time_to_beat`` of the held-out evaluation (:data:`EVALUATION_OPTIONS`; default:
        :func:`~wmr_gym.sb3.training.train`'s).

    Returns
    -------
    list of dict
        One row per run (:data:`COLUMNS`), also written to ``out/<name>.csv``.
    """
    from wmr_gym import ENV_ID

    _check(list(runs), conf, runs_dir)
    evaluation = _evaluation(evaluation)
    bad = {a: m for a, m in minutes.items() if m is not None and not m > 0}
    if bad:
        raise ValueError(f"minutes: must be > 0, got {bad}")
    specs = [RunSpec(algo=algo, seed=int(seed), run=str((runs_dir / f"{algo}_s{seed}").resolve()),
                     conf=str(Path(conf[algo]).resolve()), source=portable_path(conf[algo]),
                     minutes=minutes.get(algo),
                     overrides=dict((overrides or {}).get(algo, {})), conditions=conditions,
                     env_id=env_id or ENV_ID, command=command, **evaluation)
             for algo, seeds in runs.items() for seed in seeds]
    if not specs:
        raise ValueError("runs: no seeds to train")
    check_table(Path(out) / f"{name}.csv")
    return _run_grid(specs, out, name, address)


def _settings(specs: Sequence[RunSpec]) -> dict[str, Any]:
    """What a sweep of ``specs`` trains: the specs (less the recorded command line)
    and the SHA-256 of each hyperparameter file's contents."""
    confs = sorted({spec["conf"] for spec in specs})
    return {"runs": [{k: v for k, v in spec.items() if k != "command"} for spec in specs],
            "files": {c: hashlib.sha256(Path(c).read_bytes()).hexdigest() for c in confs}}


def _run_grid(specs: Sequence[RunSpec], out: Path, name: str, address: str | None
              ) -> list[dict[str, Any]]:
    from ray import tune

    storage = out / "ray"
    done = [_finished(Path(spec["run"])) for spec in specs]
    if all(d is not None for d in done):  # nothing to train: read back, without Ray
        check_sweep_settings(storage, name, _settings(specs),
                             tune.Tuner.can_restore(str(storage.resolve() / name)))
        results = [(spec, _run_metrics(d, spec["run"]), None)
                   for spec, d in zip(specs, done, strict=True)]
    else:
        cpus = init_ray(address)
        grid = fit_or_resume(_trial, storage, name,
                             {"run_spec": tune.grid_search(list(specs))},
                             tune.TuneConfig(max_concurrent_trials=cpus),
                             settings=_settings(specs), verbose=1)
        results = [(r.config["run_spec"], r.metrics or {}, r.error) for r in grid]
    rows = [_row(spec, metrics, error) for spec, metrics, error in results]
    rows.sort(key=lambda r: (r["algo"], r["seed"]))
    out.mkdir(parents=True, exist_ok=True)
    _write_table(rows, out / f"{name}.csv")
    return rows


def _row(spec: Mapping[str, Any], metrics: Mapping[str, Any], error: Any) -> dict[str, Any]:
    """The table's row of one run: its trial's ``metrics``, or the trial's ``error``."""
    return {"algo": spec["algo"], "seed": spec["seed"],
            "run": portable_path(metrics.get("run", spec["run"])),
            **{k: metrics.get(k) for k in COLUMNS[3:-1]},
            "status": metrics.get("status", f"error: {error!r}"[:200])}


def sweep_hyperparams(algo: str, trials: int, minutes: float | None, conf: Path, runs_dir: Path,
                      out: Path, *, seed: int = 0, conditions: Any = None,
                      address: str | None = None, search_seed: int = 0,
                      name: str | None = None, overrides: Mapping[str, Any] | None = None,
                      evaluation: Mapping[str, Any] | None = None) -> list[dict[str, Any]]:
    """Search ``algo``'s :data:`HYPERPARAM_SPACES` with Optuna (TPE) on Ray Tune.

    Each of the ``trials`` runs trains for ``minutes`` (``None``: the file's
    ``n_timesteps``) with training seed
    ``seed`` into ``runs_dir/<algo>_hp_<trial id>``; the objective is its best held-out
    score (lower is better, :func:`~wmr_gym.sb3.training.held_out_score`).
    Returns one row per trial (the sampled values as columns), also written to
    ``out/<name>.csv`` (default name ``hparams-<algo>``). ``overrides`` and
    ``evaluation`` are as in :func:`sweep_seeds` (for this algorithm).
    """
    from ray import tune
    from ray.tune.search.optuna import OptunaSearch

    from wmr_gym import ENV_ID

    _check([algo], {algo: conf}, runs_dir)
    evaluation = _evaluation(evaluation)
    if trials < 1:
        raise ValueError(f"trials: must be >= 1, got {trials}")
    if minutes is not None and not minutes > 0:
        raise ValueError(f"minutes: must be > 0 or None (the file's n_timesteps), got {minutes}")
    name = name or f"hparams-{algo}"
    check_table(Path(out) / f"{name}.csv")
    cpus = init_ray(address)
    out.mkdir(parents=True, exist_ok=True)
    base = RunSpec(algo=algo, seed=seed, run=str(runs_dir.resolve()),
                   conf=str(Path(conf).resolve()), source=portable_path(conf), minutes=minutes,
                   overrides=dict(overrides or {}), conditions=conditions, env_id=ENV_ID,
                   command="", **evaluation)
    space = {"hyperparams": {k: (tune.loguniform(lo, hi) if log else tune.uniform(lo, hi))
                             for k, (lo, hi, log) in HYPERPARAM_SPACES[algo].items()},
             "run_spec": dict(base)}
    settings = {**_settings([base]), "trials": trials, "search_seed": search_seed,
                "space": HYPERPARAM_SPACES[algo]}
    grid = fit_or_resume(_trial, out / "ray", name, space, tune.TuneConfig(
        search_alg=OptunaSearch(metric="best_held_out_score", mode="min", seed=search_seed),
        num_samples=trials, max_concurrent_trials=cpus), settings=settings, verbose=1)
    rows = [{**_row({"algo": algo, "seed": seed, "run": ""}, r.metrics or {}, r.error),
             **{k: float(v) for k, v in r.config["hyperparams"].items()}} for r in grid]
    rows.sort(key=lambda r: str(r["run"]))
    _write_table(rows, out / f"{name}.csv")
    return rows
