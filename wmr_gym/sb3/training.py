"""Training of SB3 agents on the native vector env (used by ``agents/train.py``).

:func:`train` builds the env (:func:`~wmr_gym.sb3.vec_env.make_sb3_vec_env`,
``VecMonitor``, optional ``VecNormalize``), the algorithm, and callbacks for
checkpoints (model and normalization), a wall-clock budget, and periodic
evaluation on *held-out references* through the benchmark harness, keeping
the model with the lowest median position RMSE as ``best_model``. The full
configuration is written to ``config.json`` next to the models.
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import importlib.util
import json
import os
import platform
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from wmr_gym import ENV_ID, POSTURE_ENV_ID
from wmr_gym.controllers.agent import (
    ALGORITHMS,
    Agent,
    _algorithms,
    check_model_zip,
    companion_path,
    load_statistics,
    read_run_config,
)
from wmr_gym.controllers.prior import LawPrior, extra_features
from wmr_gym.core.outputs import atomic_path, atomic_write_text, portable_path, software_versions
from wmr_gym.evaluation.posture import PostureScenario, posture_cost
from wmr_gym.evaluation.runner import run_batches
from wmr_gym.evaluation.scenarios import (
    SELECTION_FAMILIES,
    Scenario,
    reverse_selection_scenarios,
    selection_scenarios,
)
from wmr_gym.robot.conditions import mixture
from wmr_gym.sb3.action_head import zero_action_head
from wmr_gym.sb3.hyperparams import TrainingSpec
from wmr_gym.sb3.pretrain import check_pretraining, pretrain
from wmr_gym.sb3.prior import PriorVecEnv
from wmr_gym.sb3.time_to_beat import law_reference, preset_iqms, time_to_targets
from wmr_gym.sb3.vec_env import make_sb3_vec_env

try:
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback
except ImportError as exc:  # pragma: no cover
    raise ImportError("wmr_gym.sb3 needs the 'rl' extra") from exc

__all__ = ["HELD_OUT_FAMILIES", "HeldOutEvalCallback", "TimeBudgetCallback", "held_out_scenarios",
           "held_out_score", "train", "trained_prior"]

#: Reference families of the held-out evaluation (training draws from ``"random"``).
HELD_OUT_FAMILIES = SELECTION_FAMILIES


def held_out_scenarios(conditions: Any, episodes: int = 8, duration: float = 20.0,
                       env_id: str = ENV_ID) -> list[Any]:
    """Held-out evaluation scenarios.

    Tracking: the fixed families (training draws random references), small
    and large initial errors, and the spline driven in reverse
    (:func:`~wmr_gym.evaluation.scenarios.reverse_selection_scenarios`). Posture:
    each goal distribution of the suite
    (:func:`~wmr_gym.evaluation.posture.posture_suite`), run with seeds
    disjoint from the report's. ``conditions`` may be a list (a training
    mixture): every entry is evaluated.
    """
    mix = mixture(conditions)
    if env_id == POSTURE_ENV_ID:
        return [PostureScenario(f"{goals}/{c}", goals, c, episodes=episodes)
                for goals in ("any", "behind", "lateral", "rotation") for c in mix]
    return [*selection_scenarios(mix, episodes=episodes, duration=duration),
            *reverse_selection_scenarios(mix, episodes=episodes, duration=duration)]


def held_out_score(scenarios: Sequence[Any], metrics: Sequence[Sequence[dict[str, float]]],
                   timesteps: int) -> dict[str, float]:
    """One row of ``evaluations.csv``; its ``score`` (lower is better) selects ``best_model``.

    Tracking: the median position RMSE [m]. Posture: the mean time to success
    [s], an episode without success counted as twice its time limit.
    """
    row: dict[str, float] = {"timesteps": int(timesteps)}
    flat = [m for ms in metrics for m in ms]
    row["success_fraction"] = float(np.mean([m["success"] for m in flat]))
    if scenarios and isinstance(scenarios[0], PostureScenario):
        cost = [c for sc, ms in zip(scenarios, metrics, strict=True)
                for c in posture_cost(ms, sc.duration)]
        times = [m["time_to_success"] for m in flat]
        row["time_to_success_median"] = float(np.median(times))
        row["score"] = float(np.mean(cost))
    else:
        rmse = [m["position_rmse"] for m in flat]
        row["position_rmse_median"] = float(np.median(rmse))
        row["position_rmse_mean"] = float(np.mean(rmse))
        row["score"] = row["position_rmse_median"]
    return row


class TimeBudgetCallback(BaseCallback):
    """Stop training once ``seconds`` of wall time have passed.

    With ``progress``, a progress bar counts the budget's seconds (and shows
    the env steps done): SB3's own bar would count towards ``n_timesteps``,
    which a time budget rarely reaches.
    """

    def __init__(self, seconds: float, progress: bool = False) -> None:
        super().__init__()
        self.seconds = seconds
        self.start = time.perf_counter()
        self.stopped = False
        self.progress = progress
        self._bar: Any = None
        self._shown = 0

    def _on_training_start(self) -> None:
        self.start = time.perf_counter()
        if self.progress:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=round(self.seconds), unit="s", desc="time budget",
                             bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} s {postfix}")

    def _on_step(self) -> bool:
        elapsed = time.perf_counter() - self.start
        if self._bar is not None and int(elapsed) > self._shown:
            step = min(int(elapsed), self._bar.total) - self._shown
            self._shown += step
            self._bar.update(step)
            self._bar.set_postfix_str(f"{self.num_timesteps:,} env steps")
        if elapsed > self.seconds:
            self.stopped = True
            return False
        return True

    def _on_training_end(self) -> None:
        if self._bar is not None:
            self._bar.close()

    def progress_remaining(self) -> float:
        """The share of the time budget still left, in [0, 1]."""
        if not np.isfinite(self.seconds):
            return 1.0
        return max(0.0, 1.0 - (time.perf_counter() - self.start) / self.seconds)


def _schedules_follow(model: Any, budget: TimeBudgetCallback) -> type:
    """Make ``model``'s schedules (learning rate, clip range, ...) follow whichever
    budget runs out first, steps or time: SB3's progress counts steps only, so a
    time budget that stops at 2 M of 12 M steps would leave the schedules at 83 %.
    Returns the model's own class, to restore after training."""
    base = type(model)

    class FirstBudget(base):  # type: ignore[misc, valid-type]
        def _update_current_progress_remaining(self, num_timesteps: int,
                                               total_timesteps: int) -> None:
            super()._update_current_progress_remaining(num_timesteps, total_timesteps)
            self._current_progress_remaining = min(self._current_progress_remaining,
                                                   budget.progress_remaining())

    FirstBudget.__name__, FirstBudget.__qualname__ = base.__name__, base.__qualname__
    model.__class__ = FirstBudget
    return base


class HeldOutEvalCallback(BaseCallback):
    """Evaluate on held-out references every ``eval_freq`` env steps; keep the best.

    Parameters
    ----------
    scenarios : sequence of Scenario
        Evaluation scenarios (references not used in training).
    eval_freq : int
        Env steps between evaluations (all robots counted).
    out_dir : Path
        Where ``best_model.zip``, ``best_model_vecnormalize.pkl`` and
        ``evaluations.csv`` go.
    env_kwargs : dict
        The training env's options (observation layout, action mode).
    seed : int
        Seed of the evaluation episodes (the same at every evaluation).
    verbose : int
        Print one line per evaluation when > 0.
    prior : LawPrior, optional
        The law the agent's action corrects.
    eval_first : int, optional
        Env steps before the first evaluation (default ``eval_freq``); the gaps then
        double up to ``eval_freq``, so that an early score is timed to seconds.
    head_start : float
        Seconds of training before ``learn`` (the ``pretrain`` step), added to each
        evaluation's ``wall_seconds`` and ``train_seconds``.

    Notes
    -----
    Each row of ``evaluations.csv`` records ``wall_seconds`` (since training
    started) and ``train_seconds`` (the same, less the time of the earlier
    evaluations), and for tracking the IQM per preset (``iqm_<preset>``).
    """

    def __init__(self, scenarios: Sequence[Scenario], eval_freq: int, out_dir: Path,
                 env_kwargs: dict[str, Any], seed: int = 10_000, verbose: int = 0,
                 prior: LawPrior | None = None, eval_first: int | None = None,
                 head_start: float = 0.0) -> None:
        super().__init__(verbose)
        #: Training seconds before ``learn`` (pretraining), counted in both clocks.
        self.head_start = float(head_start)
        self.prior = prior
        self.scenarios = list(scenarios)
        self.eval_freq = max(1, int(eval_freq))
        self.out_dir = out_dir
        self.env_kwargs = env_kwargs
        self.seed = seed
        self.best = float("inf")
        previous = out_dir / "evaluations.csv"
        if previous.exists():  # a resumed run keeps its best score
            with previous.open() as fh:
                scores = [float(r.get("score") or r["position_rmse_median"])
                          for r in csv.DictReader(fh)]
            self.best = min(scores, default=self.best)
        self.eval_first = max(1, min(int(eval_first or self.eval_freq), self.eval_freq))
        #: The env steps at which the next evaluation is due, and the gap before it.
        self.next_eval = self._gap = self.eval_first
        self.history: list[dict[str, float]] = []
        self.start = time.perf_counter()
        #: Wall time spent in the evaluations so far [s].
        self.eval_seconds = 0.0

    def _on_training_start(self) -> None:
        self.start = time.perf_counter()
        self.eval_seconds = 0.0
        self._gap = self.eval_first
        self.next_eval = self.num_timesteps + self._gap

    def _advance(self) -> None:
        """The next due step: the gaps double from ``eval_first`` up to ``eval_freq``."""
        self._gap = min(2 * self._gap, self.eval_freq)
        self.next_eval = self.num_timesteps + self._gap

    def evaluate(self) -> dict[str, float]:
        """Run the held-out scenarios now; save the model if it is the best so far."""
        vn = self.model.get_vec_normalize_env()
        stats = None
        if vn is not None:  # frozen statistics, without the training envs
            stats = copy.copy(vn)
            stats.obs_rms = copy.deepcopy(vn.obs_rms)
            stats.venv = None
            stats.training = False
        agent = Agent(self.model, stats, self.env_kwargs, name="eval", prior=self.prior)
        began = time.perf_counter()
        # the scenarios side by side: one network call per step for all of them
        metrics = [m for m, _ in run_batches(agent, self.scenarios, seed=self.seed)]
        row = held_out_score(self.scenarios, metrics, self.num_timesteps)
        wall = began - self.start + self.head_start
        row.update(wall_seconds=round(wall, 3), train_seconds=round(wall - self.eval_seconds, 3))
        if not isinstance(self.scenarios[0], PostureScenario):
            row.update({f"iqm_{c}": v for c, v in preset_iqms(self.scenarios, metrics).items()})
        self.eval_seconds += time.perf_counter() - began
        self.history.append(row)
        for key, value in row.items():
            if key != "timesteps":
                self.logger.record(f"eval/{key}", value)
        _append_row(self.out_dir / "evaluations.csv", row)
        if row["score"] < self.best:
            self.best = row["score"]
            _save_model(self.model, self.out_dir / "best_model.zip")
            if vn is not None:
                _save_stats(vn, companion_path(self.out_dir / "best_model.zip"))
        if self.verbose:
            print(f"[eval] {row['timesteps']} steps: score {row['score']:.4f} (best "
                  f"{self.best:.4f}), success {row['success_fraction']:.2f}")
        return row

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.next_eval:
            self.evaluate()
            self._advance()
        return True


def _append_row(path: Path, row: dict[str, float]) -> None:
    """Append ``row`` to the CSV table ``path`` (a new file gets the row's columns as
    its header; a resumed run's older table keeps its own columns)."""
    fields = list(row)
    if path.exists():
        with path.open(newline="") as fh:
            fields = next(csv.reader(fh), fields)
    with path.open("a", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        if fh.tell() == 0:
            writer.writeheader()
        writer.writerow(row)


def _save_model(model: Any, path: Path) -> None:
    """``model.save`` to ``path`` (a ``.zip``) atomically, without the absolute path
    of its TensorBoard folder (a committed model holds no path of this machine)."""
    log, model.tensorboard_log = model.tensorboard_log, None
    try:
        with atomic_path(path, suffix=".zip") as tmp:
            model.save(tmp)
    finally:
        model.tensorboard_log = log


def _save_stats(vec_normalize: Any, path: Path) -> None:
    """``VecNormalize.save`` to ``path`` atomically."""
    with atomic_path(path, suffix=".pkl") as tmp:
        vec_normalize.save(str(tmp))


def check_run_dir(out_dir: str | Path, resume: str | Path | None = None) -> Path:
    """Check the run directory of :func:`train` before any work.

    A run goes into a new or empty directory; an existing run is continued
    only by resuming one of its own checkpoints (``resume`` inside it). A
    directory that holds anything else is refused: nothing is overwritten.

    Raises
    ------
    ValueError
        If ``out_dir`` is a file, or a non-empty directory that ``resume`` does
        not continue.
    FileNotFoundError
        If ``resume`` is given and is not a file.
    """
    out = Path(out_dir).resolve()
    if resume is not None and not Path(resume).is_file():
        raise FileNotFoundError(f"resume: no checkpoint at {resume}")
    if out.exists() and not out.is_dir():
        raise ValueError(f"out_dir: {out} is a file, not a run directory")
    if out.is_dir() and any(out.iterdir()):
        if resume is None:
            raise ValueError(f"out_dir: {out} is not empty (it holds "
                             f"{sorted(p.name for p in out.iterdir())[:3]}...); continue that "
                             f"run with --resume CHECKPOINT or choose another directory")
        if out not in Path(resume).resolve().parents:
            raise ValueError(f"out_dir: {out} is not empty, and the checkpoint {resume} is not "
                             f"one of its own; resume into the run directory that holds it or "
                             f"into a new directory")
    return out


def check_resume(resume: str | Path, algo: str, spec: TrainingSpec, env_id: str = ENV_ID
                 ) -> Any:
    """Check the checkpoint ``resume`` of an ``algo`` run on ``env_id`` before any
    work; returns its ``VecNormalize`` statistics (``None`` when ``spec`` does
    not normalize).

    Raises
    ------
    ValueError
        One line naming the file: not a model (cut, empty, foreign, without
        its ``data`` entry), a model of another algorithm or of another
        observation shape than the run's env, damaged statistics or
        statistics of another observation size.
    FileNotFoundError
        If the statistics that ``spec`` needs are missing.
    """
    shape = check_model_zip(resume, algo, f"this run trains {algo}")
    kwargs = dict(spec.env_kwargs)  # a mixture's robots share one observation shape
    first = mixture(kwargs.pop("conditions", "realistic"))[0]
    env = gym.make(env_id, conditions=first, **kwargs)
    expected = (env.observation_space.shape[0] + extra_features(spec.prior),)
    env.close()
    if expected != shape:
        raise ValueError(f"{resume}: takes observations of shape {shape}, this run's env "
                         f"gives {expected}; resume with the run's own hyperparameters "
                         "(env_kwargs)")
    if spec.normalize is None:
        return None
    stats = companion_path(resume)
    if not stats.is_file():
        raise FileNotFoundError(f"{stats}: missing; the checkpoint {Path(resume).name} needs "
                                "the VecNormalize statistics saved beside it")
    return load_statistics(stats, shape)


def trained_prior(prior: LawPrior, resume: str | Path | None = None) -> LawPrior:
    """The prior a run trains with: ``prior`` holding the tuned gains its law uses
    (:meth:`~wmr_gym.controllers.prior.LawPrior.with_gain_values`). A run that resumes
    a checkpoint keeps the gains the checkpoint's run recorded for the same law (its
    ``config.json``, in the checkpoint's folder or the one above), so tuning the laws
    between the two does not change the law under a half-trained network.

    Raises
    ------
    ValueError
        If that ``config.json`` is not readable JSON or its ``prior`` is not valid
        (:func:`~wmr_gym.controllers.agent.read_run_config`).
    """
    if resume is not None and prior.gains is not None and prior.gain_values is None:
        for folder in Path(resume).resolve().parents[:2]:
            record = folder / "config.json"
            if not record.is_file():
                continue
            recorded = read_run_config(record)[1]
            if (recorded is not None and recorded.gain_values is not None
                    and (recorded.law, recorded.gains) == (prior.law, prior.gains)):
                return dataclasses.replace(prior, gain_values=recorded.gain_values)
            break
    return prior.with_gain_values()


def _build_model(algo: str, spec: TrainingSpec, venv: Any, seed: int,
                 resume: str | Path | None, stats: Any, tb_log: str | None
                 ) -> tuple[Any, Any]:
    """The model to train and its (normalized) env: loaded from the checkpoint
    ``resume`` with its statistics ``stats`` (:func:`check_resume`) and replay
    buffer, or new from ``spec`` (its mean-action layer zeroed with
    ``spec.zero_action_init``; a resumed model keeps its weights)."""
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise
    from stable_baselines3.common.vec_env import VecNormalize

    cls = _algorithms()[algo]
    if resume is not None:
        resume = Path(resume)
        if stats is not None:
            stats.set_venv(venv)
            venv = stats
        try:
            model = cls.load(resume, env=venv, device="cpu", tensorboard_log=tb_log)
        except Exception as exc:  # what check_resume cannot see fails deep inside SB3
            raise ValueError(f"{resume}: not a loadable {algo} checkpoint "
                             f"({type(exc).__name__}: {exc})") from None
        buffer = companion_path(resume, "replay_buffer")
        if algo != "ppo" and buffer.is_file():
            model.load_replay_buffer(str(buffer))
        return model, venv
    if spec.normalize is not None:
        norm = dict(spec.normalize)
        if "gamma" in spec.algo_kwargs:
            norm.setdefault("gamma", spec.algo_kwargs["gamma"])
        venv = VecNormalize(venv, **norm)
    kwargs = dict(spec.algo_kwargs)
    if spec.noise is not None:
        kind, std = spec.noise
        n_act = venv.action_space.shape[0]
        noise_cls = NormalActionNoise if kind == "normal" else OrnsteinUhlenbeckActionNoise
        kwargs["action_noise"] = noise_cls(np.zeros(n_act), std * np.ones(n_act))
    model = cls(spec.policy, venv, seed=seed, verbose=0, device="cpu", tensorboard_log=tb_log,
                **kwargs)
    if spec.zero_action_init:
        zero_action_head(model)
    return model, venv


def _outcome(model: Any, evaluator: Any, budget: Any, final: Any, seconds: float, done: int,
             max_seconds: float | None, env_id: str, head_start: float = 0.0
             ) -> dict[str, Any]:
    """What a finished run adds to its ``config.json``: steps, time (``train_seconds``
    includes the ``head_start`` of pretraining, ``steps_per_second`` is RL's alone),
    the budgets and the held-out scores."""
    return {
        "trained_timesteps": int(model.num_timesteps),
        "train_seconds": round(seconds + head_start, 1),
        "stopped_by_time_budget": budget.stopped,
        "schedules_follow": "the first budget to run out (steps or time)" if max_seconds
        else "steps",
        "final_progress_remaining": round(float(model._current_progress_remaining), 4),
        "steps_per_second": round((model.num_timesteps - done) / max(seconds, 1e-9), 1),
        "best_held_out_score": evaluator.best, "final_held_out": final,
        **({"best_held_out_rmse_median": evaluator.best} if env_id == ENV_ID else {}),
    }


def _pretrain(model: Any, spec: TrainingSpec, env_kwargs: dict[str, Any], conditions: Any,
              seed: int, verbose: int) -> dict[str, Any]:
    """:func:`~wmr_gym.sb3.pretrain.pretrain` for a new run, with a line before and
    after it when ``verbose``; returns its record."""
    settings = spec.pretrain
    assert settings is not None
    if verbose:
        print(f"pretrain: {settings.robots} robots a preset driven by {settings.expert} "
              f"for {settings.steps} periods, then {settings.epochs} epochs of cloning",
              flush=True)
    cloned = pretrain(model, settings, env_kwargs, conditions, spec.prior, seed)
    if verbose:
        print(f"pretrain: {cloned['samples']} samples, mse {cloned['mse']:.4g}, "
              f"{cloned['seconds']:.1f} s", flush=True)
    return cloned


def _time_lines(times: dict[str, Any], reference: dict[str, dict[str, Any]]) -> str:
    """The times to the targets, one line each, as training prints them."""
    lines = []
    for cond, law in reference.items():
        hit = times[f"beat_{cond}"]
        what = (f"{hit['train_seconds']:.1f} s of training ({hit['wall_seconds']:.1f} s wall, "
                f"{hit['timesteps']:,} steps)" if hit else "not within this run")
        lines.append(f"time to beat the best law ({cond}: {law['policy']}, IQM "
                     f"{law['iqm']:.4f} m): {what}")
    near = times["near_best"]
    lines.append(f"time to within {100 * times['tolerance']:.0f} % of the best score "
                 f"({times['best_score']:.4f}): " + (
                     f"{near['train_seconds']:.1f} s of training ({near['wall_seconds']:.1f} s "
                     f"wall, {near['timesteps']:,} steps)" if near else "none evaluated"))
    return "\n".join(lines)


def train(algo: str, spec: TrainingSpec, out_dir: str | Path, *, seed: int = 0,
          resume: str | Path | None = None, eval_freq: int | None = None,
          eval_first: int | None = None, eval_episodes: int = 8,
          checkpoint_freq: int | None = None,
          max_seconds: float | None = None, progress_bar: bool = True,
          time_to_beat: bool = True,
          tensorboard: bool | None = None, verbose: int = 1,
          command: str = "", source: str = "", env_id: str = ENV_ID) -> dict[str, Any]:
    """Train ``algo`` as ``spec`` says and save everything under ``out_dir``.

    Parameters
    ----------
    algo : {"ppo", "sac", "td3"}
    spec : TrainingSpec
        From :func:`~wmr_gym.sb3.hyperparams.read_hyperparams`; a list in
        ``env_kwargs["conditions"]`` trains on a mixture.
    out_dir : str or Path
        Run directory: ``model.zip``, ``vecnormalize.pkl``, ``best_model*``,
        ``checkpoints/``, ``evaluations.csv``, ``config.json``, ``tb/``. New or
        empty, or the run that ``resume`` continues (:func:`check_run_dir`).
    seed : int
        Seed of the algorithm and of the first reset.
    resume : path, optional
        A checkpoint ``.zip``; its ``*_vecnormalize_*.pkl`` (and, for SAC and
        TD3, ``*_replay_buffer_*.pkl``) is loaded too and training continues
        up to ``spec.n_timesteps`` in total.
    eval_freq, checkpoint_freq : int, optional
        Env steps between held-out evaluations / checkpoints (default: a
        twentieth / a fifth of the budget).
    eval_first : int, optional
        Env steps before the first evaluation (default ``eval_freq``); the gaps
        double from there up to ``eval_freq``.
    max_seconds : float, optional
        Wall-clock budget; training stops when it is spent, and the schedules
        (learning rate, clip range, ...) follow whichever budget runs out first,
        steps or time. A run with a time budget therefore depends on the
        machine's speed; give ``n_timesteps`` alone for a reproducible run.
    time_to_beat : bool
        Tracking: before training, run the laws on the selection scenarios
        (:func:`~wmr_gym.sb3.time_to_beat.law_reference`, about 10 s a preset) and
        record the times to beat them (``time_to_targets``); ``False`` skips both.
    tensorboard : bool, optional
        Log to ``out_dir/tb`` (default: when tensorboard is installed).
    command, source : str
        The command line and the hyperparameter file, recorded in ``config.json``.
    env_id : str
        The task: ``wmr_gym/UnicycleTracking-v0`` or ``wmr_gym/UnicyclePosture-v0``.

    Returns
    -------
    dict
        The configuration written to ``config.json`` (with the timings).
    """
    from stable_baselines3.common.vec_env import VecMonitor

    if algo not in ALGORITHMS:
        raise ValueError(f"algo: must be one of {ALGORITHMS}, got {algo!r}")
    if algo == "ppo" and spec.noise is not None:
        raise ValueError("noise_type: action noise is for off-policy algorithms (sac, td3)")
    check_pretraining(spec.pretrain, algo, env_id, spec.env_kwargs)
    out = check_run_dir(out_dir, resume)  # before any work: never overwrite another run
    stats = check_resume(resume, algo, spec, env_id) if resume is not None else None
    if spec.prior is not None:  # the run records the gains its law has (a retune keeps them)
        spec = dataclasses.replace(spec, prior=trained_prior(spec.prior, resume))
    env_kwargs = dict(spec.env_kwargs)
    conditions = env_kwargs.pop("conditions", "realistic")
    venv: Any = make_sb3_vec_env(spec.n_envs, conditions, seed=seed, env_id=env_id,
                                 **env_kwargs)
    if spec.prior is not None:
        venv = PriorVecEnv(venv, spec.prior)
    venv = VecMonitor(venv)
    if tensorboard is None:
        tensorboard = importlib.util.find_spec("tensorboard") is not None
    tb_log = str(out / "tb") if tensorboard else None
    model, venv = _build_model(algo, spec, venv, seed, resume, stats, tb_log)
    cloned = (_pretrain(model, spec, env_kwargs, conditions, seed, verbose)
              if spec.pretrain is not None and resume is None else None)
    head_start = cloned["seconds"] if cloned else 0.0  # training time before learn()
    out.mkdir(parents=True, exist_ok=True)
    done = int(model.num_timesteps)
    remaining = max(0, spec.n_timesteps - done)
    eval_freq = eval_freq or max(1, spec.n_timesteps // 20)
    checkpoint_freq = checkpoint_freq or max(1, spec.n_timesteps // 5)
    scenarios = held_out_scenarios(conditions, episodes=eval_episodes, env_id=env_id)
    # the laws' scores on the same scenarios and seeds, before the clock starts
    reference = law_reference(scenarios) if env_id == ENV_ID and time_to_beat else {}
    config: dict[str, Any] = {
        "algo": algo, "env_id": env_id, "law_reference": reference,
        "env_kwargs": {**env_kwargs, "conditions": conditions},
        "hyperparams": spec.raw, "hyperparams_file": portable_path(source) if source else "",
        "prior": spec.prior.as_dict() if spec.prior else None, "pretrain": cloned,
        "n_timesteps": spec.n_timesteps, "seed": seed,
        "resumed_from": portable_path(resume) if resume else None, "command": command,
        "held_out_scenarios": [s.name for s in scenarios], "versions": software_versions(),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores",
    }
    atomic_write_text(out / "config.json", json.dumps(config, indent=2, default=str))
    evaluator = HeldOutEvalCallback(scenarios, eval_freq, out, config["env_kwargs"],
                                    verbose=verbose, prior=spec.prior, eval_first=eval_first,
                                    head_start=head_start)
    # a time budget gets a bar of its own: SB3's counts towards n_timesteps; the
    # pretraining spent part of it
    budget = TimeBudgetCallback(max(0.0, max_seconds - head_start) if max_seconds
                                else float("inf"),
                                progress=progress_bar and bool(max_seconds))
    checkpoints = CheckpointCallback(max(1, checkpoint_freq // spec.n_envs),
                                     str(out / "checkpoints"), save_vecnormalize=True,
                                     save_replay_buffer=algo != "ppo")
    t0 = time.perf_counter()
    own_class = _schedules_follow(model, budget) if max_seconds else type(model)
    try:
        model.learn(remaining, callback=[checkpoints, evaluator, budget],
                    progress_bar=progress_bar and not max_seconds,
                    reset_num_timesteps=resume is None, tb_log_name="run")
    finally:
        model.__class__ = own_class
    seconds = time.perf_counter() - t0
    last = evaluator.history[-1] if evaluator.history else None
    final = last if last and last["timesteps"] == model.num_timesteps else evaluator.evaluate()
    _save_model(model, out / "model.zip")
    vn = model.get_vec_normalize_env()
    if vn is not None:
        _save_stats(vn, companion_path(out / "model.zip"))
    config.update(_outcome(model, evaluator, budget, final, seconds, done, max_seconds,
                           env_id, head_start))
    if reference:
        config["time_to_targets"] = time_to_targets(evaluator.history, reference)
        if verbose:
            print(_time_lines(config["time_to_targets"], reference))
    atomic_write_text(out / "config.json", json.dumps(config, indent=2, default=str))
    venv.close()
    return config
