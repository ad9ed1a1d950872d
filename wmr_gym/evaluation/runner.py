"""One episode runner for every task, and the registry of the tasks it runs.

A task of the benchmark (:class:`EvaluationTask`) names its scenario type, its vector
env, the env options a policy may set and a recorder: what is kept of each step and
how an episode's metrics and trace are made. :func:`run_batch` runs a scenario's
episodes as one vector-env batch for any task, :func:`run_batches` several scenarios'
batches side by side; :func:`task_of` finds a scenario's task, so suites, training's
evaluations and the report need no branch per task.
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from wmr_gym.controllers.base import POLICY_ENV_KEYS

__all__ = ["EvaluationTask", "Recorder", "TASKS", "register_task", "run_batch", "run_batches",
           "check_policy", "solver_failures", "scenario_env_kwargs", "task_of"]


def scenario_env_kwargs(factory: Any, scenario: Any,
                        allowed: Sequence[str] = POLICY_ENV_KEYS) -> dict[str, Any]:
    """The env arguments of ``scenario`` plus the factory's own ``env_kwargs``,
    which may only set the options in ``allowed`` (the task's policy options).

    Raises
    ------
    ValueError
        If the factory sets an option that the scenario owns (reference,
        conditions, robot, ...), which would make the comparison unfair.
    """
    extra = dict(getattr(factory, "env_kwargs", None) or {})
    owned = sorted(set(extra) - set(allowed))
    if owned:
        raise ValueError(f"env_kwargs: a policy may only set {list(allowed)}; "
                         f"{owned} belong to the scenario")
    return {**scenario.env_kwargs(), **extra}


class Recorder(Protocol):
    """What a task keeps of a batch of ``n`` episodes as they run."""

    def start(self, info: Mapping[str, Any]) -> None:
        """The state after the reset (the vector env's batched info)."""

    def feedforward(self, info: Mapping[str, Any]) -> NDArray[np.float64]:
        """The feedforward ``(n, 2)`` [m/s, rad/s] the next action is taken against."""

    def record(self, k: int, action: NDArray[np.float64], feedforward: NDArray[np.float64],
               info: Mapping[str, Any], terminated: NDArray[np.bool_],
               rows: NDArray[np.bool_]) -> None:
        """Step ``k``'s action, its outcome and the state after it, for ``rows``."""

    def metrics(self, i: int, length: int, compute_us: float) -> dict[str, float]:
        """Episode ``i``'s metrics after ``length`` steps, the policy's compute time
        per step and robot ``compute_us`` [us]."""

    def trace(self, i: int, length: int) -> Any:
        """Episode ``i``'s time series (for figures)."""


def solver_failures(policy: Any, n: int) -> NDArray[np.int64]:
    """The failed solves so far of each of ``n`` rows of ``policy`` (MPC's
    ``failures``); zeros for a policy that solves nothing."""
    count = getattr(policy, "failures", None)
    if count is None or np.shape(count) != (n,):
        return np.zeros(n, dtype=np.int64)
    return np.asarray(count, dtype=np.int64)


@dataclasses.dataclass(frozen=True)
class EvaluationTask:
    """A task as the benchmark runs it.

    Parameters
    ----------
    name : str
        ``"tracking"`` or ``"posture"``.
    scenario_type : type
        Its scenarios' class (:class:`~wmr_gym.evaluation.scenarios.Scenario`, ...).
    vector_env : callable
        ``vector_env(n, **env_kwargs)``: the task's vector env of ``n`` rows.
    policy_env_keys : tuple of str
        Env options a policy's factory may set (its ``env_kwargs``).
    recorder : callable
        ``recorder(venv, policy, steps)``: a :class:`Recorder` for one batch.
    metrics : mapping
        The per-episode metrics by name, with their units.
    env_id : str
        The registered Gymnasium id (an agent trained on it runs this task's suites).
    default_policies : callable
        ``default_policies()``: the policies a report runs on this task's suites beside
        the ones it is given (the posture laws), by name.
    """

    name: str
    scenario_type: type
    vector_env: Callable[..., Any]
    policy_env_keys: tuple[str, ...]
    recorder: Callable[[Any, Any, int], Recorder]
    metrics: Mapping[str, str]
    env_id: str
    default_policies: Callable[[], dict[str, Any]] = dict


#: The benchmark's tasks by name (each module that defines one registers it).
TASKS: dict[str, EvaluationTask] = {}


def register_task(task: EvaluationTask) -> EvaluationTask:
    """Add ``task`` to :data:`TASKS` (by its name) and return it."""
    TASKS[task.name] = task
    return task


def task_of(scenario: Any) -> EvaluationTask:
    """The task whose scenarios ``scenario`` is one of; ``ValueError`` otherwise."""
    for task in TASKS.values():
        if isinstance(scenario, task.scenario_type):
            return task
    raise ValueError(f"no task runs a {type(scenario).__name__}; tasks: {sorted(TASKS)}")


def _checked_action(policy: Any, action: Any, n: int, name: str | None = None
                    ) -> NDArray[np.float64]:
    """``n`` actions as the env gets them (float32), in float64; ``ValueError`` naming the
    policy (``name``, else its class) where ``predict`` returned another shape (a
    transposed or flat batch is not reshaped silently) or no real numbers."""
    label = repr(name) if name is not None else type(policy).__name__
    try:
        arr = np.asarray(action)
    except (TypeError, ValueError):
        arr = np.asarray(None)
    if arr.dtype.kind not in "iuf":
        raise ValueError(f"policy {label}: predict returned {arr.dtype} actions, not real "
                         "numbers")
    if arr.shape != (n, 2) and not (n == 1 and arr.shape == (2,)):
        raise ValueError(f"policy {label}: predict returned actions of shape {arr.shape} for "
                         f"{n} observations; expected ({n}, 2)")
    return arr.astype(np.float64).reshape(n, 2).astype(np.float32).astype(np.float64)


def check_policy(name: str, factory: Any, scenario: Any, seed: int = 0) -> None:
    """Before any work: build ``factory``'s policy for ``scenario``'s env and take
    one decision on a batch of two observations.

    Raises
    ------
    ValueError
        One line naming the policy ``name``: the factory or ``predict`` raised
        (the exception's kind and message), the factory returned no policy, or
        ``predict`` returned actions of another shape than ``(2, 2)`` or no
        real numbers.
    """
    task = task_of(scenario)
    kwargs = scenario_env_kwargs(factory, scenario, task.policy_env_keys)
    with contextlib.closing(task.vector_env(2, **kwargs)) as venv:
        try:
            built = factory(venv, scenario)
        except ValueError:
            raise
        except Exception as exc:  # a user's code may raise anything
            raise ValueError(f"policy {name!r}: building it for the env raised "
                             f"{type(exc).__name__}: {exc}") from None
        policy = _checked_policy(built, name)
        obs, _ = venv.reset(seed=seed)
        try:
            action = policy.predict(obs, deterministic=True)[0]
        except Exception as exc:
            raise ValueError(f"policy {name!r}: predict raised {type(exc).__name__} on its "
                             f"first observations: {exc}") from None
    _checked_action(policy, action, 2, name)


def _checked_policy(policy: Any, name: str | None = None) -> Any:
    """``policy`` if it has ``predict``; ``ValueError`` naming it otherwise."""
    if not callable(getattr(policy, "predict", None)):
        label = repr(name) if name is not None else "factory"
        raise ValueError(f"policy {label}: the factory returned a {type(policy).__name__} "
                         "with no predict(observation)")
    return policy


def run_batch(factory: Any, scenario: Any, seed: int = 0,
              options: Mapping[str, Any] | None = None, task: EvaluationTask | None = None
              ) -> tuple[list[dict[str, float]], list[Any]]:
    """Run ``scenario.episodes`` episodes of its task as one vector-env batch: episode
    ``i`` with seed ``seed + i``; ``options`` go to ``reset`` (e.g. start poses).

    Returns
    -------
    metrics : list of dict
        One dict of the task's metrics per episode.
    traces : list
        One per episode.
    """
    batch = _Batch(factory, scenario, seed, options, task)
    while batch.running:
        t0 = time.perf_counter()
        action = batch.policy.predict(batch.obs, deterministic=True)[0]
        batch.advance(action, time.perf_counter() - t0)
    return batch.results()


def run_batches(factory: Any, scenarios: Sequence[Any], seed: int = 0
                ) -> list[tuple[list[dict[str, float]], list[Any]]]:
    """:func:`run_batch` for each of ``scenarios``, their batches stepped side by side:
    when the policies built for them can decide together (a ``predict_together``
    static method, as :class:`~wmr_gym.controllers.agent.Agent` has: one network call
    for every row of every scenario still running), each step takes one call instead
    of one per scenario. The same episodes, seeds and metrics; with ``predict_together``
    the actions are those of one call per scenario up to the last bits of its
    arithmetic (see the policy's method), and the decision time of a call is shared
    among the scenarios by their rows.
    """
    batches = [_Batch(factory, sc, seed) for sc in scenarios]
    live = [b for b in batches if b.running]
    while live:
        for batch, (action, seconds) in zip(live, _decide(live), strict=True):
            batch.advance(action, seconds)
        live = [b for b in live if b.running]
    return [b.results() for b in batches]


def _decide(batches: Sequence[_Batch]) -> list[tuple[Any, float]]:
    """Each batch's actions for its observations now, and the seconds they took."""
    kinds = {type(b.policy) for b in batches}
    together = getattr(kinds.pop(), "predict_together", None) if len(kinds) == 1 else None
    if together is not None and len(batches) > 1:
        t0 = time.perf_counter()
        actions = together([b.policy for b in batches], [b.obs for b in batches])
        seconds = time.perf_counter() - t0
        if actions is not None:
            rows = sum(b.n for b in batches)
            return [(a, seconds * b.n / rows) for a, b in zip(actions, batches, strict=True)]
    decided = []
    for b in batches:
        t0 = time.perf_counter()
        action = b.policy.predict(b.obs, deterministic=True)[0]
        decided.append((action, time.perf_counter() - t0))
    return decided


class _Batch:
    """One scenario's episodes as the runner steps them: the vector env, the policy
    built for it, the task's recorder, and which episodes still run."""

    def __init__(self, factory: Any, scenario: Any, seed: int,
                 options: Mapping[str, Any] | None = None,
                 task: EvaluationTask | None = None) -> None:
        task = task or task_of(scenario)
        self.n = n = scenario.episodes
        self.venv = task.vector_env(n, **scenario_env_kwargs(factory, scenario,
                                                             task.policy_env_keys))
        self.policy = _checked_policy(factory(self.venv, scenario))
        self.obs, self.info = self.venv.reset(seed=seed, options=options)
        self.steps = self.venv.sim.n_steps
        self.rec = task.recorder(self.venv, self.policy, self.steps)
        self.rec.start(self.info)
        self.length = np.zeros(n, dtype=np.int64)
        self.alive = np.ones(n, dtype=bool)
        self.compute = 0.0
        self.k = 0

    @property
    def running(self) -> bool:
        return self.k < self.steps and bool(self.alive.any())

    def advance(self, action: Any, seconds: float) -> None:
        """Step ``k`` with the policy's ``action`` for :attr:`obs`, decided in ``seconds``."""
        action = _checked_action(self.policy, action, self.n)
        self.compute += seconds * self.alive.sum() / self.n
        ff = np.array(self.rec.feedforward(self.info))
        # nothing here holds the last step's outputs any more: the env writes the next
        # step into the same arrays instead of new ones (Simulator.new_outputs)
        self.obs = self.info = None
        self.obs, _, term, trunc, self.info = self.venv.step(action.astype(np.float32))
        rows = self.alive.copy()
        self.rec.record(self.k, action, ff, self.info, term, rows)
        self.k += 1
        self.length[rows] = self.k
        self.alive &= ~(term | trunc)

    def results(self) -> tuple[list[dict[str, float]], list[Any]]:
        """Each episode's metrics and trace."""
        per_step = 1e6 * self.compute / max(1, int(self.length.sum()))
        return ([self.rec.metrics(i, int(self.length[i]), per_step) for i in range(self.n)],
                [self.rec.trace(i, int(self.length[i])) for i in range(self.n)])
