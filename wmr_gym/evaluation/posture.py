"""The posture-regulation suite: scenarios, per-episode metrics and the batched runner.

Every policy sees the same seeds, so the same start poses, goals, slip
factors and noise. Episodes of a scenario run as one batch of the native
vector env (:class:`~wmr_gym.tasks.posture.UnicyclePostureVectorEnv`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from wmr_gym.controllers import BASELINES, POSTURE_BASELINES
from wmr_gym.controllers.gains import POSTURE_GAIN_LAWS, tuned_gains
from wmr_gym.core.validation import require
from wmr_gym.envs.posture import UnicyclePostureVectorEnv
from wmr_gym.evaluation.harness import TUNED_SUFFIX, CommandLog, tuned_preset, wheel_diamond
from wmr_gym.evaluation.metrics import at_constraint
from wmr_gym.evaluation.runner import EvaluationTask, register_task, run_batch, solver_failures
from wmr_gym.evaluation.scenarios import check_scenario
from wmr_gym.robot.conditions import get_conditions
from wmr_gym.robot.profiles import get_robot
from wmr_gym.tasks.posture.goals import get_goals

__all__ = ["POSTURE_BASELINES", "POSTURE_LAWS", "POSTURE_METRICS", "POSTURE_POLICIES",
           "POSTURE_POLICY_ENV_KEYS", "POSTURE_TUNED_LAWS", "POSTURE_TASK", "PostureRecorder",
           "PostureScenario", "PostureTrace", "TRACKING_CAVEAT_LAWS",
           "posture_baseline_factories", "posture_cost", "posture_episode_metrics",
           "posture_law_name",
           "posture_suite", "run_posture_episodes"]

#: The posture laws that agents are measured against (MPC left out).
POSTURE_LAWS = tuple(n for n, (cls, _) in POSTURE_BASELINES.items() if not cls.predictive)

#: The posture laws with committed tuned gains, as the report's rows name them.
POSTURE_TUNED_LAWS = tuple(f"{n}{TUNED_SUFFIX}" for n in POSTURE_LAWS if n in POSTURE_GAIN_LAWS)

#: The tracking laws run on the posture task as the caveat (``v_d = omega_d = 0``).
TRACKING_CAVEAT_LAWS = ("linearized", "nonlinear", "point_b")

#: Every baseline row of the posture task: the posture laws (MPC too), the tuned ones
#: and the tracking laws' caveat.
POSTURE_POLICIES = (*POSTURE_BASELINES, *POSTURE_TUNED_LAWS, *TRACKING_CAVEAT_LAWS)

#: Env options a posture policy may set; the scenario owns all others.
POSTURE_POLICY_ENV_KEYS = ("observation", "reward")

#: Metric names, units in brackets.
POSTURE_METRICS = {
    "success": "-", "time_to_success": "s", "final_position_error": "m",
    "final_heading_error": "rad", "path_length": "m", "reversals": "-", "effort": "-",
    "smoothness": "1/s^2", "saturated_fraction": "-", "constraint_steps": "-",
    "solver_failures": "-", "compute_us": "us",
}

#: Share of ``v_max`` below which a command counts as standing (not a direction).
REVERSAL_DEADBAND = 0.05


@dataclasses.dataclass(frozen=True)
class PostureScenario:
    """One cell of the posture protocol: a goal distribution under given conditions.

    Parameters
    ----------
    name
        Unique label.
    goals
        Preset name of :data:`~wmr_gym.tasks.posture.GOALS` or a dict of
        :class:`~wmr_gym.tasks.posture.GoalDistribution` fields.
    conditions
        Preset name or dict of :class:`~wmr_gym.robot.conditions.Conditions` fields.
    robot
        Robot profile name.
    duration
        Time limit [s].
    episodes
        Episodes (seeds ``seed .. seed + episodes - 1``), run as one batch.
    dt
        Control period [s].
    gains
        Per-policy gain overrides, e.g. ``{"polar": {"k1": 0.5}}``.
    """

    name: str
    goals: Any = "any"
    conditions: Any = "realistic"
    robot: str = "pioneer3dx"
    duration: float = 20.0
    episodes: int = 16
    dt: float = 0.05
    gains: Mapping[str, Mapping[str, Any]] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        check_scenario(self, (("goals", get_goals), ("conditions", get_conditions),
                              ("robot", get_robot)))
        for policy in self.gains:
            require(policy in POSTURE_POLICIES, "PostureScenario", "gains",
                    f"unknown policy {policy!r}; choose from {sorted(POSTURE_POLICIES)}")

    def env_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of the posture env for this scenario."""
        return {"goals": self.goals, "conditions": self.conditions, "robot": self.robot,
                "dt": self.dt, "duration": self.duration}

    def row_fields(self) -> dict[str, str]:
        """The columns that describe this scenario in a results table."""
        return {"goals": str(self.goals), "conditions": str(self.conditions)}

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def posture_suite(episodes: int = 16) -> list[PostureScenario]:
    """The posture suite: ideal/realistic/harsh x the goal distributions
    ``any``, ``behind``, ``lateral`` (parallel parking) and ``rotation``."""
    return [PostureScenario(f"{goals}/{cond}", goals, cond, episodes=episodes)
            for goals in ("any", "behind", "lateral", "rotation")
            for cond in ("ideal", "realistic", "harsh")]


def posture_baseline_factories(names: Sequence[str] | None = None) -> dict[str, Any]:
    """Factories of the posture laws (:data:`POSTURE_BASELINES`), of the tuned posture
    laws (:data:`POSTURE_TUNED_LAWS`: the committed gains of each scenario's preset,
    rows named ``<law>_tuned``) and of the tracking laws on the posture task
    (:data:`TRACKING_CAVEAT_LAWS`). ``scenario.gains`` overrides gains per row name."""
    names = list(POSTURE_POLICIES if names is None else names)
    unknown = sorted(set(names) - set(POSTURE_POLICIES))
    if unknown:
        raise ValueError(f"unknown posture policy {unknown}; choose from "
                         f"{sorted(POSTURE_POLICIES)}")

    def make(name: str) -> Any:
        tuned = name in POSTURE_TUNED_LAWS
        law = posture_law_name(name)
        cls, fixed = POSTURE_BASELINES.get(law, (BASELINES.get(law), {}))

        def factory(env: Any, sc: PostureScenario | None) -> Any:
            gains = {**fixed, **(tuned_gains(law, tuned_preset(sc)) if tuned else {}),
                     **(dict(sc.gains.get(name, {})) if sc is not None else {})}
            return cls.for_env(env, **gains)

        factory.posture_law = law in POSTURE_BASELINES  # type: ignore[attr-defined]
        return factory

    return {name: make(name) for name in names}


def posture_law_name(row: str) -> str:
    """The law a posture row runs: ``polar_2dir`` for ``polar_2dir_tuned``, else the
    row's own name."""
    return row.removesuffix(TUNED_SUFFIX) if row in POSTURE_TUNED_LAWS else row


def posture_cost(metrics: Sequence[Mapping[str, float]], duration: float) -> list[float]:
    """Each episode's cost [s] for a search or a model selection: its time to success,
    or twice the time limit ``duration`` [s] without success."""
    return [m["time_to_success"] if m["success"] else 2.0 * duration for m in metrics]


def posture_episode_metrics(pose: NDArray[np.float64], error: NDArray[np.float64],
                            command: NDArray[np.float64], saturated: NDArray[np.bool_],
                            limits: tuple[float, float], dt: float, success: bool,
                            compute_us: float, wheel: tuple[float, float] | None = None,
                            solver_failures: int = 0) -> dict[str, float]:
    """Metrics of one posture episode.

    Parameters
    ----------
    pose : ndarray, shape (T + 1, 3)
        True poses from the start on.
    error : ndarray, shape (T + 1, 3)
        True goal errors ``(e1, e2, e3)``.
    command : ndarray, shape (T, 2)
        Applied ``(v, omega)`` [m/s, rad/s].
    saturated : ndarray of bool, shape (T,)
        Whether the command was clipped or scaled by the limits.
    limits : (v_max, omega_max)
    dt : float
        Control period [s].
    success : bool
        The episode ended in success (after ``T`` periods).
    compute_us : float
        Policy compute time per step and robot [us].
    wheel : (d / 2, r phi_max), optional
        The wheel-speed diamond where the env limits the wheels (``constraint_steps``,
        :func:`~wmr_gym.evaluation.metrics.at_constraint`).
    solver_failures : int
        The policy's failed solves in the episode (MPC; 0 for the others).

    Notes
    -----
    ``time_to_success`` is ``T dt`` (``inf`` without success); ``reversals``
    counts the changes of driving direction, with commands below
    :data:`REVERSAL_DEADBAND` ``v_max`` counting as standing.
    """
    u = np.asarray(command) / np.asarray(limits)
    du = np.diff(u, axis=0) / dt if len(u) > 1 else np.zeros((1, 2))
    moving = np.sign(u[:, 0])[np.abs(u[:, 0]) >= REVERSAL_DEADBAND]
    return {
        "success": float(success),
        "time_to_success": float(len(u) * dt) if success else np.inf,
        "final_position_error": float(np.hypot(error[-1, 0], error[-1, 1])),
        "final_heading_error": float(abs(error[-1, 2])),
        "path_length": float(np.sum(np.linalg.norm(np.diff(pose[:, :2], axis=0), axis=1))),
        "reversals": float(np.count_nonzero(np.diff(moving))),
        "effort": float(np.mean(np.sum(u**2, axis=1))) if len(u) else 0.0,
        "smoothness": float(np.mean(np.sum(du**2, axis=1))),
        "saturated_fraction": float(np.mean(saturated)) if len(saturated) else 0.0,
        "constraint_steps": float(np.count_nonzero(at_constraint(command, saturated, limits,
                                                                 wheel))),
        "solver_failures": float(solver_failures),
        "compute_us": float(compute_us),
    }


@dataclasses.dataclass
class PostureTrace:
    """Time series of one posture episode (for figures)."""

    pose: NDArray[np.float64]
    goal: NDArray[np.float64]
    error: NDArray[np.float64]
    dt: float
    success: bool = False

    @property
    def rho(self) -> NDArray[np.float64]:
        """Distance to the goal [m] over time."""
        return np.hypot(self.error[:, 0], self.error[:, 1])


class PostureRecorder:
    """What the posture task keeps of a batch of ``n`` episodes until each ends: the
    pose and the goal error of every step, the commands (:class:`CommandLog`: whether
    the limits changed them too), and success."""

    def __init__(self, venv: Any, policy: Any, steps: int) -> None:
        n = self.n = venv.num_envs
        self.map, self.dt, self.goals = venv.action_map, venv.dt, venv.goal_poses()
        self.pose = np.zeros((steps + 1, n, 3))
        self.err = np.zeros((steps + 1, n, 3))
        self.commands = CommandLog(steps, n, venv.action_map)
        self.success = np.zeros(n, dtype=bool)
        self.zero_ff = np.zeros((n, 2))
        self.wheel, self.policy = wheel_diamond(venv), policy
        self.failures = np.zeros(n, dtype=np.int64)

    def start(self, info: Mapping[str, Any]) -> None:
        self.pose[0], self.err[0] = info["pose"], info["error"]

    def feedforward(self, info: Mapping[str, Any]) -> NDArray[np.float64]:
        return self.zero_ff  # the goal is a reference at rest

    def record(self, k: int, action: NDArray[np.float64], ff: NDArray[np.float64],
               info: Mapping[str, Any], terminated: NDArray[np.bool_],
               rows: NDArray[np.bool_]) -> None:
        self.commands.record(k, action, ff, info["command"])
        self.pose[k + 1], self.err[k + 1] = info["pose"], info["error"]
        self.success |= rows & info["is_success"]
        self.failures[rows] = solver_failures(self.policy, self.n)[rows]

    def metrics(self, i: int, length: int, compute_us: float) -> dict[str, float]:
        limits = (self.map.v_max, self.map.omega_max)
        return posture_episode_metrics(self.pose[: length + 1, i], self.err[: length + 1, i],
                                       self.commands.applied[:length, i],
                                       self.commands.saturated[:length, i], limits,
                                       self.dt, bool(self.success[i]), compute_us, self.wheel,
                                       int(self.failures[i]))

    def trace(self, i: int, length: int) -> PostureTrace:
        return PostureTrace(self.pose[: length + 1, i].copy(), self.goals[i].copy(),
                            self.err[: length + 1, i].copy(), self.dt, bool(self.success[i]))


#: The posture task as the benchmark runs it.
POSTURE_TASK = register_task(EvaluationTask(
    "posture", PostureScenario, UnicyclePostureVectorEnv, POSTURE_POLICY_ENV_KEYS,
    PostureRecorder, POSTURE_METRICS, "wmr_gym/UnicyclePosture-v0",
    lambda: posture_baseline_factories()))


def run_posture_episodes(factory: Any, scenario: PostureScenario, seed: int = 0,
                         options: Mapping[str, Any] | None = None
                         ) -> tuple[list[dict[str, float]], list[PostureTrace]]:
    """Run ``scenario.episodes`` posture episodes as one vector-env batch
    (:func:`~wmr_gym.evaluation.runner.run_batch`).

    ``options`` are handed to ``reset`` (``initial_pose``, ``goal_pose``,
    e.g. a ring of starts around one goal).

    Returns
    -------
    metrics : list of dict
        One dict of :data:`POSTURE_METRICS` per episode.
    traces : list of PostureTrace
        One per episode.
    """
    return run_batch(factory, scenario, seed, options, task=POSTURE_TASK)
