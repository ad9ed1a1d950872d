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
from there. Later decisions start from the previous plan (moved up a stage
every ``stage_periods`` decisions) and take ``iterations`` steps.

No reversals (``one_direction``): the polar law drives a goal in one direction,
forwards or backwards, and the first plan's direction bounds the sign of ``v``
in every plan of the episode (``v_k >= 0`` or ``v_k <= 0``). Without the bound
the plan parks the last centimetres in small manoeuvres (1.7 reversals an
episode under ideal conditions, where the laws need none).

Dual mode (``terminal_radius``): within the radius of the goal the polar law,
held to the episode's direction (``v`` of the other sign is cut to zero), takes
over, and the MPC plans afresh once the robot is twice the radius away (the
terminal set of dual-mode MPC, Michalska and Mayne 1993). A nominal model
cannot brake for a lag or a delay it does not know, and a plan bound to one
direction cannot back up from an overshoot; the law's speed falls with the
distance. :meth:`NMPCRegulator.for_env` sets the radius to 0 (MPC all the way)
where the conditions have no disturbance and to
:data:`DISTURBED_TERMINAL_RADIUS` where they do. The terminal law's commands
are inside the box and the diamond; the env's acceleration limits apply to
them as to every law's.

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
from wmr_gym.core.jit import tree_cached_jit
from wmr_gym.core.validation import check_nonnegative, check_positives, require
from wmr_gym.robot.actions import ActionMap
from wmr_gym.robot.kinematics import saturation_factor, unicycle_step, wrap_angle
from wmr_gym.tasks.posture.goals import relative_pose
from wmr_gym.tasks.posture.stage import polar_coordinates

__all__ = ["NMPCRegulator", "DISTURBED_TERMINAL_RADIUS"]

#: The terminal set's radius [m] that :meth:`NMPCRegulator.for_env` chooses where the
#: conditions disturb the robot (:attr:`~wmr_gym.robot.conditions.Conditions.disturbed`):
#: measured on 16 episodes of each goal family, 0.3 m left 6 % of the realistic
#: episodes short of the goal, 0.5 m none (docs/baselines.md).
DISTURBED_TERMINAL_RADIUS = 0.5


def _regulate_batch_plain(obs, err_col, n_stage, sq, dt, index, coef, bound_base, rate_rows, steps,
                    plans, last, limits, out, failures, act, direction,
                    v_rows):  # pragma: no cover - compiled
    """One decision per row of ``obs``: ``steps[i]`` Gauss-Newton steps from the row's
    plan towards its goal ``obs[i, err_col:err_col + 3]``; the first input to ``out``.
    A row's ``direction`` (+1 forward, -1 backward, 0 either) bounds the sign of its
    planned ``v`` through the rows ``v_rows[k] = (upper, lower)`` of stage ``k``'s ``v``."""
    nu = 2 * n_stage
    # 7 rows a stage: the 5 of the pose and the input, and 2 of the input's change
    ref, uref, res, jac, hess, grad, bound, delta, u = work_arrays(n_stage, 7, index.shape[0])
    queue, loop = np.zeros((1, 2)), np.zeros(2)  # the nominal model has no actuators
    base = np.empty_like(bound_base)
    for i in range(obs.shape[0]):
        base[:] = bound_base
        low, high = -limits[0], limits[0]
        if direction[i] > 0:  # -v_k <= 0
            low = 0.0
            for k in range(n_stage):
                base[v_rows[k, 1]] = 0.0
        elif direction[i] < 0:  # v_k <= 0
            high = 0.0
            for k in range(n_stage):
                base[v_rows[k, 0]] = 0.0
        for k in range(n_stage):
            for j in range(3):
                ref[3 * k + j] = obs[i, err_col + j]
        for j in range(nu):
            u[j] = plans[i, j]
        if gauss_newton(u, steps[i], ref, uref, sq, dt, index, coef, base, rate_rows,
                        last[i], 2, act, queue, loop, res, jac, hess, grad, bound, delta):
            for j in range(nu):
                plans[i, j] = u[j]
        else:
            failures[i] += 1
            for j in range(0, nu, 2):
                plans[i, j] = min(high, max(low, plans[i, j]))
                plans[i, j + 1] = min(limits[1], max(-limits[1], plans[i, j + 1]))
        out[i, 0], out[i, 1] = plans[i, 0], plans[i, 1]
        last[i, 0], last[i, 1] = plans[i, 0], plans[i, 1]


#: :func:`_regulate_batch_plain` compiled into numba's disk cache once, not in every process: its
#: build is named after the text of every module its call tree reads
#: (:func:`~wmr_gym.core.jit.tree_cached_jit`), so an edited helper is compiled anew.
_regulate_batch = tree_cached_jit(_regulate_batch_plain)


def _speed_rows(index: NDArray[np.int64], coef: NDArray[np.float64], rate_rows: int,
                n_stage: int) -> NDArray[np.int64]:
    """``(N, 2)``: the rows ``v_k <= v_max`` and ``-v_k <= v_max`` of
    :func:`~wmr_gym.controllers.mpc.constraint_rows` for each stage ``k``."""
    rows = np.full((n_stage, 2), -1, dtype=np.int64)
    for r in range(rate_rows, index.shape[0]):
        single = index[r, 0] == index[r, 1] and coef[r, 1] == 0.0
        if single and index[r, 0] % 2 == 0:
            rows[index[r, 0] // 2, 0 if coef[r, 0] > 0 else 1] = r
    return rows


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
    one_direction : bool
        Keep the direction of travel of the polar law's first plan for the whole
        episode (``v >= 0`` or ``v <= 0`` in every plan): no reversals. ``False``:
        the plan may reverse.
    terminal_radius : float
        The terminal set's radius [m] (dual mode): within it of the goal the polar law
        drives (the law of the first plan); leaving it plans afresh. ``0``: MPC
        all the way.
    """

    name = "nmpc"
    predictive = True

    def __init__(self, layout: Any, action_map: ActionMap, dt: float = 0.05,
                 horizon: int = 40, stage_periods: int = 2, q_p: float = 100.0,
                 q_theta: float = 1.0, r_v: float = 0.1, r_omega: float = 0.01,
                 s_v: float = 0.1, s_omega: float = 0.01, terminal: float = 10.0,
                 diamond: tuple[float, float] | None = None,
                 rate: tuple[float, float] | None = None, iterations: int = 1,
                 first_iterations: int = 20, one_direction: bool = True,
                 terminal_radius: float = 0.0) -> None:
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
        require(isinstance(one_direction, bool | np.bool_), "NMPCRegulator", "one_direction",
                f"must be True or False, got {one_direction!r}")
        self.one_direction = bool(one_direction)
        check_nonnegative("NMPCRegulator", "terminal_radius", terminal_radius)
        self.terminal_radius = float(terminal_radius)
        self._v_rows = _speed_rows(self._index, self._coef, self._rate_rows, self.horizon)
        self._sq = np.sqrt([self.q_p, 2.0 * self.q_theta, self.r_v, self.r_omega,
                            self.terminal, self.s_v, self.s_omega])
        self._limits = np.array([action_map.v_max, action_map.omega_max])
        self._half, self._rim = diamond if diamond is not None else (0.5, math.inf)
        # gauss_newton's actuator parameters (delay, substeps, alpha, dv, dw): none
        self._act = np.array([0.0, 1.0, 1.0, math.inf, math.inf])
        self._warm = PolarRegulator(layout, action_map, both_directions=True)
        self._forward = PolarRegulator(layout, action_map)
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
        values.setdefault("terminal_radius", DISTURBED_TERMINAL_RADIUS
                          if config.conditions.disturbed else 0.0)
        return super().for_env(env, gains, conditions, **values)  # type: ignore[return-value]

    def reset(self, n: int = 0) -> None:
        """Forget the plans (a new batch of ``n`` episodes)."""
        self._plans = np.zeros((n, 2 * self.horizon))
        self._last = np.zeros((n, 2))
        self._started = np.zeros(n, dtype=np.bool_)
        self._age = np.zeros(n, dtype=np.int64)
        self._direction = np.zeros(n)
        self._terminal = np.zeros(n, dtype=np.bool_)
        self.failures = np.zeros(n, dtype=np.int64)

    @property
    def gains(self) -> dict[str, Any]:
        return {"horizon": self.horizon, "stage_periods": self.stage_periods, "q_p": self.q_p,
                "q_theta": self.q_theta, "r_v": self.r_v, "r_omega": self.r_omega,
                "s_v": self.s_v, "s_omega": self.s_omega, "terminal": self.terminal,
                "one_direction": self.one_direction, "terminal_radius": self.terminal_radius}

    def predict(self, observation: ArrayLike, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[NDArray[np.float32], None]:
        """SB3-style ``predict``; rows whose ``episode_start`` is true start afresh."""
        starts = forget_rows(self._started, episode_start)
        self._last[starts] = 0.0  # the robot starts at rest
        return super().predict(observation, state, episode_start, deterministic)

    def polar_inputs(self, goal_error: NDArray[np.float64],
                     direction: NDArray[np.float64] | None = None
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The polar law's ``(v, omega)`` for goal errors ``(n, 3)``, inside the box
        and the diamond (scaled down along the command). A row's ``direction`` ``+1``
        or ``-1`` holds the law to that direction of travel (``v`` of the other sign
        is cut to zero: it turns on the spot); ``0`` or ``None``: both directions."""
        e = goal_error
        v, w = self._warm.regulate(e[:, 0], e[:, 1], e[:, 2], *polar_coordinates(e).T)
        if direction is not None and direction.any():
            held = direction != 0.0  # the forward law, on the reversed robot for -1
            m = e[held] * np.where(direction[held] < 0.0, -1.0, 1.0)[:, None]
            m[:, 2] = e[held, 2]
            hv, hw = self._forward.regulate(m[:, 0], m[:, 1], m[:, 2],
                                            *polar_coordinates(m).T)
            v[held], w[held] = np.maximum(hv, 0.0) * direction[held], hw
        return self.inside_limits(v, w)

    def inside_limits(self, v: NDArray[np.float64], w: NDArray[np.float64]
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(v, omega)`` clipped into the box, then scaled into the diamond."""
        v = np.clip(v, -self._limits[0], self._limits[0])
        w = np.clip(w, -self._limits[1], self._limits[1])
        f = saturation_factor(v, w, self._limits[0], self._limits[1], self._rim,
                              2.0 * self._half)
        return f * v, f * w

    def warm_plan(self, goal_error: NDArray[np.float64]) -> NDArray[np.float64]:
        """The polar law's plan ``(n, 2N)`` from goal errors ``(n, 3)``: its closed
        loop in the model, one decision a stage, inside the box and the diamond."""
        n = goal_error.shape[0]
        goal = np.asarray(goal_error, dtype=np.float64)  # the goal in the start frame
        pose = np.zeros((n, 3))
        plan = np.empty((n, 2 * self.horizon))
        for k in range(self.horizon):
            e = relative_pose(pose, goal)
            e[:, 2] = wrap_angle(e[:, 2])
            plan[:, 2 * k], plan[:, 2 * k + 1] = self.polar_inputs(e)
            pose = unicycle_step(pose, plan[:, 2 * k], plan[:, 2 * k + 1],
                                 self.dt * self.stage_periods)
        return plan

    def command(self, observation: ArrayLike) -> NDArray[np.float64]:
        obs = self.observations(observation)
        rows = np.ascontiguousarray(obs.reshape(-1, obs.shape[-1]))
        if rows.shape[0] != self._plans.shape[0]:
            self.reset(rows.shape[0])
        err = rows[:, self.layout.error].astype(np.float64)
        out = np.empty((rows.shape[0], 2))
        rho = np.hypot(err[:, 0], err[:, 1])
        # the terminal set (dual mode): entered within terminal_radius, left beyond twice
        near = np.where(self._terminal, rho <= 2.0 * self.terminal_radius,
                        rho < self.terminal_radius) & self._started
        self._started[self._terminal & ~near] = False  # left the set: plan afresh
        self._terminal = near
        if near.any():  # the polar law, in the episode's direction
            out[near, 0], out[near, 1] = self.polar_inputs(err[near], self._direction[near])
            self._last[near] = out[near]
        far = ~near
        fresh = far & ~self._started
        steps = np.full(rows.shape[0], self.iterations, dtype=np.int64)
        if fresh.any():
            plan = self.warm_plan(err[fresh])
            direction = np.sign(plan[:, 0::2].sum(axis=1))
            self._direction[fresh] = direction if self.one_direction else 0.0
            if self.one_direction:  # the law's direction until the plan is made afresh
                plan[:, 0::2] = np.where(direction[:, None] * plan[:, 0::2] < 0.0, 0.0,
                                         plan[:, 0::2])
            self._plans[fresh] = plan
            self._age[fresh] = 0
            steps[fresh] = self.first_iterations
            self._started[fresh] = True
        move = far & ~fresh & (self._age % self.stage_periods == 0)
        self._plans[move, :-2] = self._plans[move, 2:]  # a stage done: the plan moves up
        self._age[far] += 1
        if far.any():
            index = np.flatnonzero(far)
            plans, last, fails = self._plans[index], self._last[index], self.failures[index]
            part = np.empty((index.size, 2))
            _regulate_batch(rows[index], self.layout.error.start, self.horizon, self._sq,
                            self.dt * self.stage_periods, self._index, self._coef,
                            self._bound, self._rate_rows, steps[index], plans, last,
                            self._limits, part, fails, self._act, self._direction[index],
                            self._v_rows)
            self._plans[index], self._last[index], self.failures[index] = plans, last, fails
            out[index] = part
        return out.reshape(*obs.shape[:-1], 2)
