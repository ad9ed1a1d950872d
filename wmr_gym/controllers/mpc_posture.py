"""Nonlinear model predictive posture regulation (docs/baselines.md, "Nonlinear MPC").

The tracker's problem (:mod:`wmr_gym.controllers.mpc`) with the goal as a
reference at rest: every stage's reference pose is the goal error
``e = (e1, e2, e3)`` of the observation (the goal in the robot's measured
frame), and the input is weighed against zero::

    minimize  sum_k w_k [ q_p |p_k - e_12|^2 + q_theta 2 sin^2((theta_k - e3) / 2) ]
              + sum_k [ r_v v_k^2 + r_omega omega_k^2
                        + s_v (v_k - v_k-1)^2 + s_omega (omega_k - omega_k-1)^2 ]
    subject to  the exact zero-order-hold unicycle, the box, the wheel-speed diamond
                and the rate limits (as the tracker)

``w_N = terminal`` (the terminal cost), ``w_k = 1`` before. A goal 2 m away
takes seconds to reach, so each of the ``N`` stages holds its input for
``stage_periods`` control periods (move blocking; 40 stages of 2 periods:
4 s at 0.05 s), which the exact arc of a held input predicts without error.

A posture is not stabilized by any smooth time-invariant feedback (Brockett),
and from a plan at rest the Gauss-Newton step sees no lateral motion (at
``v = 0`` the rollout's ``y`` has no gradient). So an episode's first decision
starts from the rollout, in the model, of the polar law driving in both
directions (:class:`~wmr_gym.controllers.posture.PolarRegulator`), and iterates
from there: the plan begins with the law's manoeuvre, reversals included, and
the solver may drop any. Later decisions start from the previous plan (moved
up a stage every ``stage_periods`` decisions) and take ``iterations`` steps.

Only the real-time iteration and the nominal model: the posture task has no
actuator-aware or IPOPT variant. A failed QP applies the previous plan's next
input, clipped into the box, and is counted in :attr:`NMPCRegulator.failures`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wmr_gym.controllers.base import Controller
from wmr_gym.controllers.mpc import (
    constraint_rows,
    forget_rows,
    gauss_newton,
    limit_values,
    work_arrays,
)
from wmr_gym.controllers.posture import PolarRegulator
from wmr_gym.core.jit import fresh_jit
from wmr_gym.core.validation import check_nonnegative, check_positives, require
from wmr_gym.robot.actions import ActionMap
from wmr_gym.robot.kinematics import saturation_factor, unicycle_step, wrap_angle
from wmr_gym.tasks.posture.goals import relative_pose
from wmr_gym.tasks.posture.stage import polar_coordinates

__all__ = ["NMPCRegulator"]


@fresh_jit
def _regulate_batch(obs, err_col, n_stage, sq, dt, index, coef, bound_base, rate_rows, steps,
                    plans, last, limits, out, failures, act):  # pragma: no cover - compiled
    """One decision per row of ``obs``: ``steps[i]`` Gauss-Newton steps from the row's
    plan towards its goal ``obs[i, err_col:err_col + 3]``; the first input to ``out``."""
    nu = 2 * n_stage
    # 7 rows a stage: the 5 of the pose and the input, and 2 of the input's change
    ref, uref, res, jac, hess, grad, bound, delta, u = work_arrays(n_stage, 7, index.shape[0])
    queue, loop = np.zeros((1, 2)), np.zeros(2)  # the nominal model has no actuators
    for i in range(obs.shape[0]):
        for k in range(n_stage):
            for j in range(3):
                ref[3 * k + j] = obs[i, err_col + j]
        for j in range(nu):
            u[j] = plans[i, j]
        if gauss_newton(u, steps[i], ref, uref, sq, dt, index, coef, bound_base, rate_rows,
                        last[i], 2, act, queue, loop, res, jac, hess, grad, bound, delta):
            for j in range(nu):
                plans[i, j] = u[j]
        else:
            failures[i] += 1
            for j in range(nu):
                plans[i, j] = min(limits[j % 2], max(-limits[j % 2], plans[i, j]))
        out[i, 0], out[i, 1] = plans[i, 0], plans[i, 1]
        last[i, 0], last[i, 1] = plans[i, 0], plans[i, 1]


class NMPCRegulator(Controller):
    """Nonlinear model predictive posture regulation (module docstring).

    Parameters
    ----------
    layout : PostureLayout
        The posture observation's layout.
    action_map : ActionMap
        The env's actions (absolute mode).
    dt : float
        Control period ``T`` [s].
    horizon : int
        ``N``, stages predicted.
    stage_periods : int
        Control periods each stage's input holds (the horizon is
        ``N stage_periods T``: 4 s by default).
    q_p : float
        Position weight [1/m^2].
    q_theta : float
        Heading weight [-] (on ``1 - cos``).
    r_v, r_omega : float
        Input weights [s^2/m^2], [s^2/rad^2].
    s_v, s_omega : float
        Weights of the input's change from stage to stage (and from the input sent
        last) [s^2/m^2], [s^2/rad^2]: a reversal costs ``s_v (2 v)^2``.
    terminal : float
        Factor on the last stage's pose weights [-] (the terminal cost).
    diamond : (half_track, rim_speed), optional
        The wheel-speed limit (``d / 2`` [m], ``r phi_max`` [m/s]).
    rate : (dv, domega), optional
        Largest input change per control period [m/s, rad/s].
    iterations : int
        Gauss-Newton steps per decision.
    first_iterations : int
        Gauss-Newton steps at an episode's first decision, from the polar law's plan.
    """

    name = "nmpc"
    predictive = True

    def __init__(self, layout: Any, action_map: ActionMap, dt: float = 0.05,
                 horizon: int = 40, stage_periods: int = 2, q_p: float = 10.0,
                 q_theta: float = 1.0, r_v: float = 0.1, r_omega: float = 0.01,
                 s_v: float = 0.1, s_omega: float = 0.01, terminal: float = 10.0,
                 diamond: tuple[float, float] | None = None,
                 rate: tuple[float, float] | None = None, iterations: int = 1,
                 first_iterations: int = 20) -> None:
        super().__init__(layout, action_map)
        require(hasattr(layout, "polar"), "NMPCRegulator", "layout",
                f"needs the posture observation (wmr_gym/UnicyclePosture-v0), got a "
                f"{type(layout).__name__}")
        check_positives("NMPCRegulator", dt=dt, q_p=q_p, q_theta=q_theta, r_v=r_v,
                        r_omega=r_omega, terminal=terminal)
        for field, value in (("s_v", s_v), ("s_omega", s_omega)):
            check_nonnegative("NMPCRegulator", field, value)
        for field, value in (("horizon", horizon), ("stage_periods", stage_periods),
                             ("iterations", iterations), ("first_iterations", first_iterations)):
            require(isinstance(value, int | np.integer) and not isinstance(value, bool)
                    and 1 <= value <= 200, "NMPCRegulator", field,
                    f"must be a whole number in [1, 200], got {value!r}")
        require(action_map.mode == "absolute", "NMPCRegulator", "action_mode",
                f"must be 'absolute', got {action_map.mode!r}")
        self.dt, self.horizon, self.stage_periods = float(dt), int(horizon), int(stage_periods)
        self.q_p, self.q_theta, self.r_v, self.r_omega = (float(q_p), float(q_theta),
                                                           float(r_v), float(r_omega))
        self.terminal, self.iterations = float(terminal), int(iterations)
        self.first_iterations, self.diamond, self.rate = int(first_iterations), diamond, rate
        self._index, self._coef, self._bound, self._rate_rows = constraint_rows(
            self.horizon, action_map.v_max, action_map.omega_max, diamond, rate,
            self.stage_periods)
        self.s_v, self.s_omega = float(s_v), float(s_omega)
        self._sq = np.sqrt([self.q_p, 2.0 * self.q_theta, self.r_v, self.r_omega,
                            self.terminal, self.s_v, self.s_omega])
        self._limits = np.array([action_map.v_max, action_map.omega_max])
        self._half, self._rim = diamond if diamond is not None else (0.5, math.inf)
        # gauss_newton's actuator parameters (delay, substeps, alpha, dv, dw): none
        self._act = np.array([0.0, 1.0, 1.0, math.inf, math.inf])
        self._warm = PolarRegulator(layout, action_map, both_directions=True)
        self.reset(0)

    @classmethod
    def for_env(cls, env: Any, gains: str | None = None, conditions: str | None = None,
                **values: Any) -> NMPCRegulator:
        """Build it for a wmr_gym posture env: its period, the wheel-speed diamond
        where the conditions limit the wheels, the rate limits where they limit
        accelerations (see :meth:`Controller.for_env`)."""
        base = getattr(env, "unwrapped", env)
        config = getattr(base, "config", None)
        if config is None or not hasattr(config, "tolerance"):
            raise ValueError(f"NMPCRegulator.for_env: {type(base).__name__} is no wmr_gym "
                             "posture env")
        limit_values(config, values)
        return super().for_env(env, gains, conditions, **values)  # type: ignore[return-value]

    def reset(self, n: int = 0) -> None:
        """Forget the plans (a new batch of ``n`` episodes)."""
        self._plans = np.zeros((n, 2 * self.horizon))
        self._last = np.zeros((n, 2))
        self._started = np.zeros(n, dtype=np.bool_)
        self._age = np.zeros(n, dtype=np.int64)
        self.failures = np.zeros(n, dtype=np.int64)

    @property
    def gains(self) -> dict[str, Any]:
        return {"horizon": self.horizon, "stage_periods": self.stage_periods, "q_p": self.q_p,
                "q_theta": self.q_theta, "r_v": self.r_v, "r_omega": self.r_omega,
                "s_v": self.s_v, "s_omega": self.s_omega, "terminal": self.terminal}

    def predict(self, observation: ArrayLike, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[NDArray[np.float32], None]:
        """SB3-style ``predict``; rows whose ``episode_start`` is true start afresh."""
        forget_rows(self._started, episode_start)
        return super().predict(observation, state, episode_start, deterministic)

    def warm_plan(self, goal_error: NDArray[np.float64]) -> NDArray[np.float64]:
        """The polar law's plan ``(n, 2N)`` from goal errors ``(n, 3)``: its closed
        loop in the model, one decision a stage, inside the box and the diamond."""
        n = goal_error.shape[0]
        goal = np.asarray(goal_error, dtype=np.float64)  # the goal in the start frame
        pose = np.zeros((n, 3))
        plan = np.empty((n, 2 * self.horizon))
        law = self._warm
        for k in range(self.horizon):
            e = relative_pose(pose, goal)
            e[:, 2] = wrap_angle(e[:, 2])
            v, w = law.regulate(e[:, 0], e[:, 1], e[:, 2], *polar_coordinates(e).T)
            v = np.clip(v, -self._limits[0], self._limits[0])
            w = np.clip(w, -self._limits[1], self._limits[1])
            f = saturation_factor(v, w, self._limits[0], self._limits[1], self._rim,
                                  2.0 * self._half)
            plan[:, 2 * k], plan[:, 2 * k + 1] = f * v, f * w
            pose = unicycle_step(pose, plan[:, 2 * k], plan[:, 2 * k + 1],
                                 self.dt * self.stage_periods)
        return plan

    def command(self, observation: ArrayLike) -> NDArray[np.float64]:
        obs = self.observations(observation)
        rows = np.ascontiguousarray(obs.reshape(-1, obs.shape[-1]))
        if rows.shape[0] != self._plans.shape[0]:
            self.reset(rows.shape[0])
        err = rows[:, self.layout.error]
        fresh = ~self._started
        steps = np.full(rows.shape[0], self.iterations, dtype=np.int64)
        if fresh.any():
            self._plans[fresh] = self.warm_plan(err[fresh])
            self._last[fresh] = 0.0  # the robot starts at rest
            self._age[fresh] = 0
            steps[fresh] = self.first_iterations
            self._started[fresh] = True
        move = ~fresh & (self._age % self.stage_periods == 0)
        self._plans[move, :-2] = self._plans[move, 2:]  # a stage done: the plan moves up
        self._age += 1
        out = np.empty((rows.shape[0], 2))
        _regulate_batch(rows, self.layout.error.start, self.horizon, self._sq,
                        self.dt * self.stage_periods, self._index, self._coef, self._bound,
                        self._rate_rows, steps, self._plans, self._last, self._limits, out,
                        self.failures, self._act)
        return out.reshape(*obs.shape[:-1], 2)
