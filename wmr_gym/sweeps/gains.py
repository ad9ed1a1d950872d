"""Gain tuning of the analytical laws on Ray Tune with an Optuna search.

For each law and conditions preset, :func:`tune_gains` searches the law's
gains within :data:`GAIN_SPACES`, with seeds disjoint from the report's, and the
same number of trials for every law. A tracking law's objective is the median
position RMSE over the scenarios the agents are model-selected on
(:func:`~wmr_gym.evaluation.scenarios.selection_scenarios`), a lost episode counted
as infinitely bad (so the median moves only when more than half are lost); a posture
law's is the mean time to success over the posture suite's goal distributions, an
episode without success counted as twice the time limit (:func:`gain_objective`).
:func:`sweep_gains` runs every (law, preset) and writes one tidy table of trials
and the tuned gains (``wmr_gym/data/tuned_gains.json``), which :func:`tuned_gains`
and ``Controller.for_env(env, gains="tuned", conditions=...)`` load by name.

Ray starts a local instance by default (``address=None``) or joins a cluster
(``address="ray://host:10001"`` or ``"auto"``); an interrupted sweep resumes
from its experiment folder.
"""

from __future__ import annotations

import csv
import dataclasses
import datetime
import io
import json
import math
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wmr_gym.controllers.gains import GAIN_SPACES, OBJECTIVES, POSTURE_GAIN_LAWS, objective_unit
from wmr_gym.core.outputs import atomic_write_text, portable_path, software_versions

__all__ = ["TUNING_SEED", "check_sweep_settings", "default_gains", "earlier_trials",
           "fit_or_resume", "tuned_law_class",
           "gain_objective", "init_ray", "sweep_gains", "tune_gains", "check_sweep_outputs"]

#: The header's first columns of the trials table a gains sweep writes.
_TRIALS_HEADER = "conditions,law,trial"


def _ours(path: Path, kind: str) -> bool:
    """Whether the file at ``path`` is a gains sweep's ``kind`` output ("gains", "trials")."""
    try:
        if kind == "trials":
            with path.open(newline="") as fh:
                return fh.readline().startswith(_TRIALS_HEADER)
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    return isinstance(data, dict) and "gains" in data and "search" in data


def check_sweep_outputs(out: str | Path, gains_file: str | Path | None = None
                        ) -> tuple[Path, Path]:
    """Before any work: the folder ``out`` and the gains file (default
    ``out/tuned_gains.json``) may receive a sweep's outputs. Each of
    ``out/trials.csv`` and the gains file must be new or an earlier output of a
    gains sweep: a file of the user's is never overwritten. Returns both paths.

    Raises
    ------
    ValueError
        Naming the option and the file.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out: {out} is a file, not a folder")
    gains = Path(gains_file) if gains_file is not None else out / "tuned_gains.json"
    option = "--gains-file" if gains_file is not None else "--out"
    if gains_file is not None and not gains.parent.is_dir():
        raise ValueError(f"--gains-file: no folder {gains.parent}")
    for path, kind, what in ((gains, "gains", option), (out / "trials.csv", "trials", "--out")):
        if path.exists() and (not path.is_file() or not _ours(path, kind)):
            raise ValueError(f"{what}: {path} is not a {kind} file of `wmr-gym sweep gains`; "
                             "not overwritten, choose another path")
    return gains, out / "trials.csv"

#: First seed of the tuning episodes: disjoint from the report's (0 ..) and from the
#: agents' held-out evaluation (10000 ..).
TUNING_SEED = 20_000

def gain_objective(law: str, gains: Mapping[str, float], conditions: str, episodes: int = 8,
                   seed: int = TUNING_SEED) -> float:
    """``law``'s objective with ``gains`` under ``conditions``
    (:data:`~wmr_gym.controllers.gains.OBJECTIVES`): a
    tracking law's median position RMSE [m] on the selection scenarios (a lost episode
    counts as ``inf``), a posture law's mean time to success [s] on the posture
    suite's scenarios (:func:`~wmr_gym.evaluation.posture.posture_cost`)."""
    if law in POSTURE_GAIN_LAWS:
        return _posture_objective(law, gains, conditions, episodes, seed)
    from wmr_gym.evaluation.harness import baseline_factories, run_episodes
    from wmr_gym.evaluation.scenarios import selection_scenarios

    factory = baseline_factories([law])[law]
    values = []
    for sc in selection_scenarios(conditions, episodes=episodes):
        sc = dataclasses.replace(sc, gains={law: dict(gains)})
        metrics, _ = run_episodes(factory, sc, seed)
        values += [m["position_rmse"] if m["success"] else math.inf for m in metrics]
    return float(np.median(values))


def _posture_objective(law: str, gains: Mapping[str, float], conditions: str, episodes: int,
                       seed: int) -> float:
    """A posture law's mean time to success [s] (:func:`gain_objective`)."""
    from wmr_gym.evaluation.posture import (
        posture_baseline_factories,
        posture_cost,
        posture_suite,
        run_posture_episodes,
    )

    factory = posture_baseline_factories([law])[law]
    cost = []
    for sc in posture_suite(episodes):
        if sc.conditions == conditions:
            metrics, _ = run_posture_episodes(
                factory, dataclasses.replace(sc, gains={law: dict(gains)}), seed)
            cost += posture_cost(metrics, sc.duration)
    return float(np.mean(cost))


#: How far the objective of an earlier sweep's best trial, measured again, may lie
#: from its record (relative) for the sweep to be continued: other episodes, seeds or
#: code move it by more; another CPU's arithmetic by less.
CONTINUE_RTOL = 1e-3


def _trial_rows(table: Sequence[Mapping[str, Any]], path: Path, law: str, cond: str
                ) -> list[dict[str, float]]:
    """The trials of ``law`` under ``cond`` among the rows of the trials table at ``path``
    (:func:`~wmr_gym.evaluation.tuning_report.read_trials`, in trial order): the gains of
    :data:`GAIN_SPACES`, ``objective`` and ``seconds``; ``ValueError`` naming the file
    where one is missing or out of bounds."""
    rows = [r for r in table if r["law"] == law and r["conditions"] == cond]
    if not rows:
        raise ValueError(f"--continue-from: {portable_path(path)} has no trials of {law} "
                         f"under {cond}")
    if [r["trial"] for r in rows] != list(range(len(rows))):
        raise ValueError(f"--continue-from: {portable_path(path)}: the trials of {law} under "
                         f"{cond} are not numbered 0 .. {len(rows) - 1}")
    out = []
    for r in rows:
        missing = sorted(set(GAIN_SPACES[law]) - set(r["gains"]))
        if missing:
            raise ValueError(f"--continue-from: {portable_path(path)}, {law} {cond} trial "
                             f"{r['trial']}: no number for {missing}")
        row = {**{k: r["gains"][k] for k in GAIN_SPACES[law]},
               "objective": r["objective"], "seconds": r["seconds"]}
        for k, (lo, hi, _) in GAIN_SPACES[law].items():
            if not lo <= row[k] <= hi:
                raise ValueError(f"--continue-from: {portable_path(path)}, {law} {cond} trial "
                                 f"{r['trial']}: {k} = {row[k]} outside its bounds "
                                 f"[{lo}, {hi}]")
        out.append(row)
    return out


def earlier_trials(path: str | Path, laws: Sequence[str], conditions: Sequence[str],
                   episodes: int = 8, seed: int = TUNING_SEED
                   ) -> dict[tuple[str, str], list[dict[str, float]]]:
    """The trials of every (law, preset) in an earlier sweep's trials table at ``path``,
    for a sweep that continues them (:func:`sweep_gains`). Before any work, each search
    must be there with every gain inside :data:`GAIN_SPACES`, and its best trial,
    measured again with ``episodes`` and ``seed``, must reproduce its recorded
    objective within :data:`CONTINUE_RTOL`: the trials were measured on this objective.

    Raises
    ------
    ValueError
        Naming the file, the law, the preset and what is wrong.
    """
    from wmr_gym.evaluation.tuning_report import read_trials

    path = Path(path)
    if not path.is_file() or not _ours(path, "trials"):
        raise ValueError(f"--continue-from: {portable_path(path)} is not a trials table of "
                         "`wmr-gym sweep gains`")
    try:
        table = read_trials(path)
    except ValueError as exc:
        raise ValueError(f"--continue-from: {exc}") from None
    out = {}
    for cond in conditions:
        for law in laws:
            rows = _trial_rows(table, path, law, cond)
            best = min(rows, key=lambda r: r["objective"])
            again = _recorded(gain_objective(law, {k: best[k] for k in GAIN_SPACES[law]},
                                             cond, episodes, seed))
            if not math.isclose(again, best["objective"], rel_tol=CONTINUE_RTOL):
                raise ValueError(
                    f"--continue-from: {portable_path(path)}: the best trial of {law} under "
                    f"{cond} measures {again:.6g} {objective_unit(law)} now against "
                    f"{best['objective']:.6g} recorded: it was measured with other episodes "
                    f"or seeds (here {episodes} from {seed}) or other code")
            out[(law, cond)] = rows
    return out


#: The objective a trial records for ``inf`` (a tracking law that lost over half its
#: episodes): Optuna takes finite numbers only.
LOST_OBJECTIVE = 1e9


def _recorded(objective: float) -> float:
    """``objective`` as a trial records it: :data:`LOST_OBJECTIVE` for ``inf``."""
    return objective if math.isfinite(objective) else LOST_OBJECTIVE


def _trial(config: dict[str, Any]) -> dict[str, float]:  # runs in a Ray worker
    from wmr_gym import set_threads

    set_threads(1)  # one core per trial: Ray runs the trials side by side
    gains = {k: v for k, v in config.items() if not k.startswith("_")}
    t0 = time.perf_counter()
    objective = gain_objective(config["_law"], gains, config["_conditions"],
                               config["_episodes"], config["_seed"])
    return {"objective": _recorded(objective),
            "seconds": time.perf_counter() - t0}


def init_ray(address: str | None = None) -> int:
    """Join the Ray cluster at ``address``, or start a local instance with every core
    (``address=None``); returns the cluster's CPUs (at least 1)."""
    import ray

    ray.init(address=address, include_dashboard=False, log_to_driver=False,
             ignore_reinit_error=True, **({} if address else {"num_cpus": os.cpu_count()}))
    return max(1, int(ray.cluster_resources().get("CPU", 1)))


def check_sweep_settings(storage: Path, name: str, settings: Mapping[str, Any],
                         restorable: bool) -> Path:
    """The record ``storage/<name>.settings.json`` of what the experiment ``name`` was
    started with. A ``restorable`` experiment must have been started with the same
    ``settings`` (JSON: the runs, their files' contents, the search), else resuming it
    would return its old trials for other settings.

    Raises
    ------
    ValueError
        If the experiment is restorable and its record is missing or differs.
    """
    record = storage.resolve() / f"{name}.settings.json"
    held = json.loads(record.read_text()) if restorable and record.is_file() else None
    wanted = json.loads(json.dumps(settings, sort_keys=True, default=str))
    if restorable and held != wanted:
        keys = (["its record is missing"] if held is None else
                [k for k in sorted(set(held) | set(wanted)) if held.get(k) != wanted.get(k)])
        raise ValueError(f"out: {portable_path(storage / name)} holds a sweep started with "
                         f"other settings ({', '.join(keys)}); resuming it would return its "
                         "old trials. Give another --out, or remove that folder to start "
                         "again")
    return record


def fit_or_resume(trainable: Any, storage: Path, name: str, param_space: Mapping[str, Any],
                  tune_config: Any, settings: Mapping[str, Any], verbose: int = 0) -> Any:
    """Run the Ray Tune experiment ``storage/name`` of ``trainable`` (one CPU a trial),
    or resume it (its errored trials restarted) if it exists and was started with the
    same ``settings`` (:func:`check_sweep_settings`); returns its results."""
    from ray import tune

    trainable = tune.with_resources(trainable, {"cpu": 1})
    path = storage.resolve() / name
    restorable = tune.Tuner.can_restore(str(path))
    record = check_sweep_settings(storage, name, settings, restorable)
    if restorable:
        tuner = tune.Tuner.restore(str(path), trainable, resume_errored=True,
                                   restart_errored=True)
    else:
        storage.mkdir(parents=True, exist_ok=True)
        atomic_write_text(record, json.dumps(settings, sort_keys=True, indent=1, default=str))
        tuner = tune.Tuner(trainable, param_space=dict(param_space), tune_config=tune_config,
                           run_config=tune.RunConfig(storage_path=str(storage.resolve()),
                                                     name=name, verbose=verbose))
    return tuner.fit()


def tuned_law_class(law: str) -> type:
    """The controller class of a law of :data:`GAIN_SPACES` (a posture law's by its posture
    name: ``nmpc`` is the tracking MPC here)."""
    from wmr_gym.controllers import BASELINES, POSTURE_BASELINES

    return POSTURE_BASELINES[law][0] if law in POSTURE_GAIN_LAWS else BASELINES[law]


def default_gains(law: str) -> dict[str, float]:
    """``law``'s default value of each gain in :data:`GAIN_SPACES`, where every one lies
    within its bounds (else empty: the search starts from its own samples)."""
    params = tuned_law_class(law).gain_defaults()
    values = {k: params.get(k) for k in GAIN_SPACES[law]}
    inside = all(isinstance(v, int | float) and lo <= v <= hi
                 for v, (lo, hi, _) in zip(values.values(), GAIN_SPACES[law].values(),
                                           strict=True))
    return {k: float(v) for k, v in values.items()} if inside else {}


def _previous_sweep(path: Path) -> dict[str, Any]:
    """An earlier sweep's gains file at ``path`` (checked ours), or empty."""
    return json.loads(path.read_text()) if path.is_file() else {}


def tune_gains(law: str, conditions: str, trials: int, storage: Path, *, episodes: int = 8,
               seed: int = TUNING_SEED, search_seed: int = 0, concurrent: int | None = None,
               earlier: Sequence[Mapping[str, float]] = ()) -> list[dict[str, Any]]:
    """Search ``law``'s gains for ``conditions`` with ``trials`` Optuna (TPE) trials on
    Ray Tune; the experiment lives in ``storage/<law>-<conditions>`` and resumes.

    ``concurrent`` trials run at once (default: one per CPU of the Ray cluster;
    left to Ray, the searcher's trials ran one at a time here). ``earlier`` trials
    (:func:`earlier_trials`) continue a search: the sampler is told their gains and
    objectives before its first trial, and none of them runs again; without them
    the first trial is the law's default gains.

    Returns one dict per new trial: the gains, ``objective`` (in the law's unit),
    ``seconds`` (its own compute) and ``start``, ``end`` (Unix times).
    """
    import ray
    from ray import tune

    if concurrent is None:
        concurrent = max(1, int(ray.cluster_resources().get("CPU", 1)))
    fixed = {"_law": law, "_conditions": conditions, "_episodes": episodes, "_seed": seed}
    settings = {"law": law, "conditions": conditions, "trials": trials, "episodes": episodes,
                "seed": seed, "search_seed": search_seed, "space": GAIN_SPACES[law]}
    if earlier:
        settings["earlier"] = [[r[k] for k in (*GAIN_SPACES[law], "objective")]
                               for r in earlier]
    grid = fit_or_resume(_trial, storage, f"{law}-{conditions}",
                         fixed if earlier else {**_ray_space(law), **fixed}, tune.TuneConfig(
        search_alg=_searcher(law, search_seed, earlier), num_samples=trials,
        max_concurrent_trials=concurrent,
        reuse_actors=True),  # a worker keeps its imports and compiled kernels
        settings=settings)
    out = []
    for result in grid:
        if result.metrics is None or "objective" not in result.metrics:
            continue
        gains = {k: float(result.config[k]) for k in GAIN_SPACES[law]}
        end = float(result.metrics["timestamp"])
        out.append({**gains, "objective": float(result.metrics["objective"]),
                    "seconds": float(result.metrics["seconds"]),
                    "start": end - float(result.metrics["time_total_s"]), "end": end})
    return out


def _ray_space(law: str) -> dict[str, Any]:
    """``law``'s gain space as Ray Tune's search space."""
    from ray import tune

    return {name: (tune.loguniform(lo, hi) if log else tune.uniform(lo, hi))
            for name, (lo, hi, log) in GAIN_SPACES[law].items()}


def _searcher(law: str, search_seed: int, earlier: Sequence[Mapping[str, float]]) -> Any:
    """The Optuna TPE searcher of :func:`tune_gains`: told the ``earlier`` trials (then it
    holds the space itself, as Optuna's distributions), else starting at the default
    gains."""
    from ray.tune.search.optuna import OptunaSearch

    if not earlier:
        first = default_gains(law)  # the first trial: the tuned gains never lose to them
        return OptunaSearch(metric="objective", mode="min", seed=search_seed,
                            points_to_evaluate=[first] if first else None)
    import optuna

    space = {name: optuna.distributions.FloatDistribution(lo, hi, log=log)
             for name, (lo, hi, log) in GAIN_SPACES[law].items()}
    return OptunaSearch(space=space, metric="objective", mode="min", seed=search_seed,
                        points_to_evaluate=[{k: r[k] for k in space} for r in earlier],
                        evaluated_rewards=[r["objective"] for r in earlier])


#: The gains file's entries by preset and law, which a sweep merges into an earlier one.
_BY_PRESET = ("gains", *(f"{kind}objective_{unit}" for unit in OBJECTIVES
                         for kind in ("", "default_")), "wall_time_s", "trial_seconds")


def _merged(previous: Mapping[str, Any], result: dict[str, Any], laws: Sequence[str],
            conditions: Sequence[str]) -> dict[str, Any]:
    """``result`` with what an earlier sweep's file ``previous`` holds of other laws and
    presets kept; ``sweeps`` lists each sweep's laws, presets, date, budget and versions."""
    keys = ("date", "budget", "versions", "ray_cpus")
    history = list(previous.get("sweeps", [{"laws": sorted(previous.get("bounds", {})),
                                            **{k: previous[k] for k in keys if k in previous}}]
                                if previous else []))
    merged = {**result, "bounds": {**previous.get("bounds", {}), **result["bounds"]}}
    for key in _BY_PRESET:
        merged[key] = {c: dict(v) for c, v in previous.get(key, {}).items()}
        for cond, by_law in result[key].items():
            merged[key].setdefault(cond, {}).update(by_law)
    merged["sweeps"] = [*history, {"laws": list(laws), "conditions": list(conditions),
                                   **{k: result[k] for k in keys}}]
    return merged


def sweep_gains(laws: Sequence[str], conditions: Sequence[str], trials: int, out: Path, *,
                episodes: int = 8, address: str | None = None, gains_file: Path | None = None,
                continue_from: Path | None = None, progress: bool = True) -> dict[str, Any]:
    """Tune every law for every preset with the same budget; write ``out/trials.csv``
    (one row per trial) and the tuned gains (``gains_file``, default
    ``out/tuned_gains.json``). An earlier sweep's gains file keeps the laws and presets
    this sweep does not tune. Each search's first trial is the law's default gains
    (:func:`default_gains`); with ``continue_from`` (an earlier sweep's trials table,
    :func:`earlier_trials`) each search goes on from that table's trials instead, with
    ``trials`` more, and ``out/trials.csv`` holds the earlier trials and then the new
    ones, numbered on. Returns the gains file's content."""
    import ray

    unknown = sorted(set(laws) - set(GAIN_SPACES))
    if unknown:
        raise ValueError(f"laws: no gain space for {unknown}; tunable: {sorted(GAIN_SPACES)}")
    if trials < 1:
        raise ValueError(f"trials: must be >= 1, got {trials}")
    gains_path, trials_path = check_sweep_outputs(out, gains_file)
    earlier = ({} if continue_from is None else
               earlier_trials(continue_from, laws, conditions, episodes))
    previous = _previous_sweep(gains_path)
    out.mkdir(parents=True, exist_ok=True)
    init_ray(address)
    rows: list[dict[str, Any]] = []
    result: dict[str, Any] = {
        "search": "Optuna TPE (ray.tune.search.optuna.OptunaSearch), seed 0 (a continued "
                  "search: the number of its earlier trials)",
        "budget": {"trials_per_law_and_preset": trials, "episodes_per_scenario": episodes,
                   **({"continued_from": portable_path(continue_from)} if continue_from
                      else {})},
        "objective": "; ".join(OBJECTIVES.values()),
        "seeds": f"{TUNING_SEED} .. {TUNING_SEED + episodes - 1} (the report uses 0 .., the "
                 "agents' held-out evaluation 10000 ..)",
        "bounds": {law: {k: list(v[:2]) for k, v in GAIN_SPACES[law].items()} for law in laws},
        "date": datetime.date.today().isoformat(), "versions": software_versions(),
        "ray_cpus": int(ray.cluster_resources().get("CPU", 0)),
        **{key: {} for key in _BY_PRESET}}
    for cond in conditions:
        for law in laws:
            before = earlier.get((law, cond), [])
            # seeded apart from the earlier search, whose random draws it would repeat
            new = tune_gains(law, cond, trials, out / "ray", episodes=episodes, earlier=before,
                             search_seed=len(before))
            if not new:
                raise RuntimeError(f"{law} {cond}: every trial failed; their errors are in "
                                   f"the Ray experiment {out / 'ray' / f'{law}-{cond}'}")
            # from the new trials' own times: right for a resumed experiment too
            wall = max(r["end"] for r in new) - min(r["start"] for r in new)
            trials_out = [*before, *new]
            best = min(trials_out, key=lambda r: r["objective"])
            default = gain_objective(law, {}, cond, episodes)
            result["gains"].setdefault(cond, {})[law] = {k: best[k] for k in GAIN_SPACES[law]}
            unit = objective_unit(law)
            result[f"objective_{unit}"].setdefault(cond, {})[law] = best["objective"]
            result[f"default_objective_{unit}"].setdefault(cond, {})[law] = default
            result["wall_time_s"].setdefault(cond, {})[law] = round(wall, 1)
            result["trial_seconds"].setdefault(cond, {})[law] = round(
                sum(r["seconds"] for r in trials_out), 1)
            rows += [{"law": law, "conditions": cond, "trial": i,
                      **{k: v for k, v in r.items() if k not in ("start", "end")}}
                     for i, r in enumerate(trials_out)]
            if progress:
                print(f"{law:10s} {cond:9s} {len(new)} trials in {wall:6.1f} s"
                      f"{f' after {len(before)} earlier' if before else ''}: "
                      f"{best['objective']:.4f} {unit} (default gains {default:.4f} {unit})",
                      flush=True)
    result = _merged(previous, result, laws, conditions)
    fields = sorted({k for r in rows for k in r}, key=lambda k: (k not in ("law", "conditions",
                                                                          "trial"), k))
    table = io.StringIO(newline="")
    writer = csv.DictWriter(table, fieldnames=fields)
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(trials_path, table.getvalue())
    atomic_write_text(gains_path, json.dumps(result, indent=1))
    return result
