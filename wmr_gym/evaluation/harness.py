"""Run policies (baselines or SB3 models) on scenarios under one protocol.

Every policy sees the same seeds, so the same initial poses, references,
slip factors and noise. Episodes of a scenario run as one batch of the
native vector env; :func:`run_episodes_loop` does the same with single envs.
"""

from __future__ import annotations

import dataclasses
import re
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from wmr_gym.controllers import BASELINES, PointBController
from wmr_gym.controllers.base import POLICY_ENV_KEYS
from wmr_gym.controllers.gains import GAIN_SPACES
from wmr_gym.core.validation import check_integer
from wmr_gym.envs.env import UnicycleTrackingEnv
from wmr_gym.envs.vector_env import UnicycleTrackingVectorEnv
from wmr_gym.evaluation.metrics import METRICS, episode_metrics
from wmr_gym.evaluation.runner import (
    EvaluationTask,
    register_task,
    run_batch,
    scenario_env_kwargs,
    solver_failures,
)
from wmr_gym.evaluation.scenarios import Scenario

__all__ = ["POLICY_ENV_KEYS", "TRACKING_TASK", "TUNED_SUFFIX", "CommandLog", "PolicyFactory",
           "Trace", "TrackingRecorder", "baseline_factories", "is_law", "is_predictive",
           "is_reference_law", "OPEN_LOOP", "policy_group", "policy_groups", "run_episodes",
           "run_episodes_loop", "run_suite", "saturated", "scenario_env_kwargs", "tuned_preset",
           "wheel_diamond"]

#: Builds a policy (anything with SB3's ``predict``) for an env and a scenario.
#: A factory may carry ``env_kwargs`` (observation layout, action mode, ...):
#: the env of each scenario is then built with them (see :func:`scenario_env_kwargs`).
PolicyFactory = Callable[[Any, Scenario], Any]



#: Suffix of the report rows whose laws use the committed tuned gains.
TUNED_SUFFIX = "_tuned"
#: The open-loop policy: a baseline, but no law to beat (it anchors the normalized score).
OPEN_LOOP = "feedforward"


def is_law(name: str) -> bool:
    """Whether a report row is an analytical baseline (default or tuned gains): a law
    or nonlinear MPC (:func:`is_predictive`)."""
    return name in BASELINES or (name.endswith(TUNED_SUFFIX)
                                 and name[: -len(TUNED_SUFFIX)] in BASELINES)


def is_predictive(name: str) -> bool:
    """Whether a report row is nonlinear MPC: the upper reference row, not one of the
    laws that the headline's best law is chosen from."""
    return is_law(name) and BASELINES[name.removesuffix(TUNED_SUFFIX)].predictive


def is_reference_law(name: str) -> bool:
    """Whether a report row is one of the laws the agents are measured against (the
    headline's best law is chosen among them): a law with default or tuned gains, not
    the open loop (:data:`OPEN_LOOP`) and not MPC (:func:`is_predictive`)."""
    return is_law(name) and name != OPEN_LOOP and not is_predictive(name)


def policy_group(name: str) -> str:
    """The policy a report row belongs to: a training run named ``<algo>_s<seed>``
    (a run of a seed sweep) belongs to ``<algo>``, whose statistics pool its seeds;
    every other name is its own group."""
    match = re.fullmatch(r"(.+)_s\d+", name)
    return match.group(1) if match else name


def policy_groups(names: Sequence[str]) -> dict[str, list[str]]:
    """The report rows ``names`` by :func:`policy_group`, in order: ``{group: its runs}``."""
    groups: dict[str, list[str]] = {}
    for name in names:
        groups.setdefault(policy_group(name), []).append(name)
    return groups


def tuned_preset(scenario: Scenario | None) -> str:
    """The preset whose tuned gains a scenario's law uses: its conditions when they
    name a preset, ``"realistic"`` for the robustness sweeps' own conditions."""
    from wmr_gym.robot.conditions import gains_preset

    return gains_preset(getattr(scenario, "conditions", None))


def baseline_factories(names: Sequence[str] | None = None, tuned: bool = False
                       ) -> dict[str, PolicyFactory]:
    """Factories of the analytical baselines with their default gains, or with
    ``tuned=True`` the committed tuned gains of each scenario's preset
    (:func:`tuned_preset`; rows named ``<law>_tuned``).

    Point B tracks the shifted reference, or ``p_d`` itself where the
    scenario is a path for point B (``scenario.point_b``); ``scenario.gains``
    overrides gains per policy.
    """
    names = list(BASELINES) if names is None else list(names)
    unknown = sorted(set(names) - set(BASELINES))
    if unknown:
        raise ValueError(f"unknown policy {unknown}; choose from {sorted(BASELINES)}")

    def make(name: str) -> PolicyFactory:
        cls = BASELINES[name]

        def factory(env: Any, sc: Scenario | None) -> Any:
            gains = dict(sc.gains.get(name, {})) if sc is not None else {}
            if cls is PointBController:
                point = sc is not None and sc.point_b
                gains.setdefault("reference", "point" if point else "shifted")
            if tuned:
                return cls.for_env(env, gains="tuned", conditions=tuned_preset(sc), **gains)
            return cls.for_env(env, **gains)

        factory.env_kwargs = cls.policy_env_kwargs()  # type: ignore[attr-defined]
        return factory

    if tuned:
        return {f"{name}{TUNED_SUFFIX}": make(name) for name in names if name in GAIN_SPACES}
    return {name: make(name) for name in names}


def saturated(action: NDArray[np.float64], requested: NDArray[np.float64],
              applied: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Whether the limits changed each row's command ``(...,)``: the action left
    ``[-1, 1]``, or the applied command differs from the one it asked for
    (:meth:`~wmr_gym.robot.actions.ActionMap.request`: the box and the wheel limits).
    The arguments have shape ``(..., 2)``.

    ``requested`` must come from the feedforward the env used (float64, e.g.
    ``info["reference_velocity"]`` before the step), not from the float32
    observation: its rounding alone exceeds the tolerance of 1e-9 relative."""
    return np.any(np.abs(action) > 1.0, axis=-1) | (
        np.linalg.norm(requested - applied, axis=-1)
        > 1e-9 * (1 + np.linalg.norm(requested, axis=-1)))


class CommandLog:
    """The commands of a batch of ``n`` episodes, step by step: the action, the
    feedforward the env used ``(v_d, omega_d)`` and the applied command
    ``(v, omega)`` [m/s, rad/s]. Every row is written each step (a row's steps after
    its episode ended are never read); whether the limits changed each command is
    derived for all steps at once (:attr:`saturated`)."""

    def __init__(self, steps: int, n: int, action_map: Any) -> None:
        self.map = action_map
        self.action = np.zeros((steps, n, 2))
        self.feedforward = np.zeros((steps, n, 2))
        self.applied = np.zeros((steps, n, 2))
        self._saturated: NDArray[np.bool_] | None = None

    def record(self, k: int, action: NDArray[np.float64], feedforward: NDArray[np.float64],
               applied: NDArray[np.float64]) -> None:
        """Step ``k``'s actions ``(n, 2)``, feedforwards and applied commands."""
        self.action[k], self.feedforward[k], self.applied[k] = action, feedforward, applied
        self._saturated = None

    @property
    def saturated(self) -> NDArray[np.bool_]:
        """``(steps, n)``: whether the limits changed each command (:func:`saturated`)."""
        if self._saturated is None:
            requested = self.map.request(self.action, self.feedforward)
            self._saturated = saturated(self.action, requested, self.applied)
        return self._saturated


def wheel_diamond(env: Any) -> tuple[float, float] | None:
    """The wheel-speed diamond ``(d / 2, r phi_max)`` of a wmr_gym env whose conditions
    limit the wheels, else None."""
    config = getattr(env, "unwrapped", env).config
    return config.robot.wheel_diamond if config.conditions.wheel_limits else None


@dataclasses.dataclass
class Trace:
    """Time series of one episode (for figures)."""

    pose: NDArray[np.float64]
    reference: NDArray[np.float64]
    position_error: NDArray[np.float64]
    dt: float


class TrackingRecorder:
    """What the tracking task keeps of a batch of ``n`` episodes until each ends: the
    pose, the reference pose and the heading error of every step, the commands
    (:class:`CommandLog`), and from the poses the position error of the policy's
    tracked point (:attr:`err`, derived for all steps at once)."""

    def __init__(self, n: int, steps: int, offset: float, action_map: Any, dt: float,
                 wheel: tuple[float, float] | None = None, policy: Any = None) -> None:
        self.n, self.offset, self.map, self.dt = n, offset, action_map, dt
        self.wheel, self.policy = wheel, policy
        self.failures = np.zeros(n, dtype=np.int64)
        self.head = np.zeros((steps + 1, n))
        self.pose = np.zeros((steps + 1, n, 3))
        self.ref = np.zeros((steps + 1, n, 3))
        self.commands = CommandLog(steps, n, action_map)
        self.lost = np.zeros(n, dtype=bool)
        self._err: NDArray[np.float64] | None = None

    @classmethod
    def for_batch(cls, venv: Any, policy: Any, steps: int) -> TrackingRecorder:
        """The recorder of one batch of ``venv`` driven by ``policy``."""
        return cls(venv.num_envs, steps, getattr(policy, "tracked_point_offset", 0.0),
                   venv.action_map, venv.dt, wheel_diamond(venv), policy)

    def state(self, k: int, pose: NDArray[np.float64], ref: NDArray[np.float64],
              error: NDArray[np.float64]) -> None:
        """Step ``k``'s poses ``(n, 3)``, reference poses and errors ``e1 e2 e3``."""
        self.pose[k], self.ref[k], self.head[k] = pose, ref, error[:, 2]
        self._err = None

    def action(self, k: int, action: NDArray[np.float64], ff: NDArray[np.float64],
               command: NDArray[np.float64], rows: NDArray[np.bool_]) -> None:
        """Step ``k``'s commands, and the solver failures so far of the ``rows`` still
        running."""
        self.commands.record(k, action, ff, command)
        self.failures[rows] = solver_failures(self.policy, self.n)[rows]

    @property
    def err(self) -> NDArray[np.float64]:
        """``(steps + 1, n)``: the distance of the tracked point (``offset`` [m] ahead
        of the wheel axle) from the reference position [m]."""
        if self._err is None:
            theta = self.pose[..., 2]
            tracked = self.pose[..., :2] + self.offset * np.stack([np.cos(theta),
                                                                   np.sin(theta)], -1)
            self._err = np.linalg.norm(self.ref[..., :2] - tracked, axis=-1)
        return self._err

    def start(self, info: Mapping[str, Any]) -> None:
        self.state(0, info["pose"], info["reference_pose"], info["error"])

    def feedforward(self, info: Mapping[str, Any]) -> NDArray[np.float64]:
        return info["reference_velocity"]  # the feedforward of this step, in float64

    def record(self, k: int, action: NDArray[np.float64], ff: NDArray[np.float64],
               info: Mapping[str, Any], terminated: NDArray[np.bool_],
               rows: NDArray[np.bool_]) -> None:
        self.action(k, action, ff, info["command"], rows)
        self.state(k + 1, info["pose"], info["reference_pose"], info["error"])
        self.lost |= rows & terminated

    def metrics(self, i: int, length: int, compute_us: float) -> dict[str, float]:
        limits = (self.map.v_max, self.map.omega_max)
        return episode_metrics(self.err[: length + 1, i], self.head[: length + 1, i],
                               self.commands.applied[:length, i],
                               self.commands.saturated[:length, i], limits, self.dt,
                               bool(self.lost[i]), compute_us, wheel=self.wheel,
                               solver_failures=int(self.failures[i]))

    def trace(self, i: int, length: int) -> Trace:
        return Trace(self.pose[: length + 1, i].copy(), self.ref[: length + 1, i].copy(),
                     self.err[: length + 1, i].copy(), self.dt)


#: The tracking task as the benchmark runs it.
TRACKING_TASK = register_task(EvaluationTask(
    "tracking", Scenario, UnicycleTrackingVectorEnv, POLICY_ENV_KEYS,
    TrackingRecorder.for_batch, METRICS, "wmr_gym/UnicycleTracking-v0"))


def _predict(policy: Any, obs: NDArray[np.float32]) -> NDArray[np.float64]:
    action, _ = policy.predict(obs, deterministic=True)
    return np.asarray(action, dtype=np.float64).reshape(obs.shape[0], 2)


def run_episodes(factory: PolicyFactory, scenario: Scenario, seed: int = 0
                 ) -> tuple[list[dict[str, float]], list[Trace]]:
    """Run ``scenario.episodes`` tracking episodes as one vector-env batch
    (:func:`~wmr_gym.evaluation.runner.run_batch`).

    Returns
    -------
    metrics : list of dict
        One dict of :data:`~wmr_gym.evaluation.metrics.METRICS` per episode.
    traces : list of Trace
        One per episode.
    """
    return run_batch(factory, scenario, seed, task=TRACKING_TASK)


def run_episodes_loop(factory: PolicyFactory, scenario: Scenario, seed: int = 0
                      ) -> tuple[list[dict[str, float]], list[Trace]]:
    """The same as :func:`run_episodes` with one single env per episode (reference)."""
    metrics, traces = [], []
    for i in range(scenario.episodes):
        env = UnicycleTrackingEnv(**scenario_env_kwargs(factory, scenario))
        policy = factory(env, scenario)
        obs, info = env.reset(seed=seed + i)
        steps = env.sim.n_steps
        rec = TrackingRecorder(1, steps, getattr(policy, "tracked_point_offset", 0.0),
                               env.action_map, env.dt, wheel_diamond(env), policy)
        compute, length = 0.0, 0
        one = np.ones(1, dtype=bool)
        rec.state(0, info["pose"][None], info["reference_pose"][None], info["error"][None])
        for k in range(steps):
            t0 = time.perf_counter()
            action = _predict(policy, obs[None]).astype(np.float32).astype(np.float64)
            compute += time.perf_counter() - t0
            ff = np.asarray(info["reference_velocity"], np.float64)[None]
            obs, _, term, trunc, info = env.step(action[0].astype(np.float32))
            rec.action(k, action, ff, info["command"][None], one)
            rec.state(k + 1, info["pose"][None], info["reference_pose"][None],
                      info["error"][None])
            length = k + 1
            rec.lost[0] = term
            if term or trunc:
                break
        metrics.append(rec.metrics(0, length, 1e6 * compute / max(1, length)))
        traces.append(rec.trace(0, length))
    return metrics, traces


#: The jobs of the suite that worker processes run (set before they fork, read by
#: :func:`_run_job`: factories are closures, which pickling would refuse).
_JOBS: list[tuple[Any, Any, int, Callable[..., Any]]] = []


def _run_job(k: int) -> tuple[list[dict[str, float]], Any]:
    factory, scenario, seed, runner = _JOBS[k]
    metrics, traces = runner(factory, scenario, seed)
    return metrics, traces[0]


def _results(jobs: list[tuple[Any, Any, int, Callable[..., Any]]], workers: int
             ) -> Iterator[tuple[list[dict[str, float]], Any]]:
    """Each job's metrics and first trace, in order: in this process, or in ``workers``
    forked processes of one thread each (each job is its own seeded batch, so the
    results are the same but for the measured compute times)."""
    if workers == 1 or len(jobs) < 2:
        for factory, scenario, seed, runner in jobs:
            metrics, traces = runner(factory, scenario, seed)
            yield metrics, traces[0]
        return
    import multiprocessing

    global _JOBS
    _JOBS = jobs
    try:
        with multiprocessing.get_context("fork").Pool(min(workers, len(jobs))) as pool:
            yield from pool.imap(_run_job, range(len(jobs)))
    finally:
        _JOBS = []


def run_suite(policies: Mapping[str, PolicyFactory], scenarios: Sequence[Any],
              seed: int = 0, suite: str = "", progress: bool = True,
              runner: Callable[..., tuple[list[dict[str, float]], list[Any]]] | None = None,
              workers: int = 1
              ) -> tuple[list[dict[str, Any]], dict[tuple[str, str], Any]]:
    """Run every policy on every scenario, each with its task's runner
    (:func:`~wmr_gym.evaluation.runner.run_batch`; ``runner`` replaces it, e.g.
    :func:`run_episodes_loop`), in ``workers`` processes (forked, one thread each;
    the rows are the same as with one, but for ``compute_us``).

    Returns
    -------
    rows : list of dict
        Tidy table: one row per (policy, scenario, episode) with the metrics
        and the scenario's configuration.
    traces : dict
        ``(policy, scenario name) -> Trace`` of the first episode.
    """
    from tqdm.auto import tqdm

    check_integer("run_suite", "workers", workers, 1, 1024)
    rows: list[dict[str, Any]] = []
    traces: dict[tuple[str, str], Any] = {}
    pairs = [(p, s) for s in scenarios for p in policies]
    jobs = [(policies[name], sc, seed, runner or run_batch) for name, sc in pairs]
    results = _results(jobs, workers)
    for (name, sc), (metrics, trace) in tqdm(zip(pairs, results, strict=True), total=len(pairs),
                                             desc=f"suite {suite}".strip(),
                                             disable=not progress, unit="run"):
        traces[(name, sc.name)] = trace
        for i, m in enumerate(metrics):
            rows.append({"suite": suite, "policy": name, "scenario": sc.name,
                         **sc.row_fields(), "episode": i, "seed": seed + i, **m})
    return rows, traces
