"""Nonlinear model predictive tracking (docs/baselines.md, "Nonlinear MPC").

At each decision the robot is the origin of its own (measured) frame, heading
0, and the observation's preview gives the next ``N`` reference poses in that
frame, one control period apart (``observation={"preview_steps": N,
"preview_stride": 1}``, which :meth:`NMPCTracker.policy_env_kwargs` declares).
The controller sees nothing else: no simulator state, no reference object.

The problem over the inputs ``u_k = (v_k, omega_k)``, ``k = 0 .. N-1``::

    minimize  sum_k w_k [ q_p |p_k - r_k|^2 + q_theta 2 sin^2((theta_k - theta_r,k) / 2) ]
              + sum_k [ r_v (v_k - v_ref,k)^2 + r_omega (omega_k - omega_ref,k)^2 ]
    subject to  x_{k+1} = f(x_k, u_k)   (the env's exact zero-order hold, x_0 = 0)
                |v_k| <= v_max, |omega_k| <= omega_max
                |v_k| + (d / 2) |omega_k| <= r phi_max        (where the wheels limit)
                |u_k - u_{k-1}| <= (a_max, alpha_max) T       (where accelerations are limited)

``w_k = 1`` and ``w_N = terminal``; ``2 sin^2(x / 2) = 1 - cos x`` needs no
wrapped angle. ``u_ref`` is the input that moves the reference from one
preview pose to the next in one period (for a constant-velocity stretch,
exactly the feedforward), from pose differences, which the localization
noise does not change. ``u_{-1}`` is the controller's own last output (at an
episode's start, the feedforward: the env starts the robot at the nominal
velocity).

Two solvers:

* ``"rti"`` (default): real-time iteration. One Gauss-Newton step per decision
  (``iterations``), from the previous plan shifted by one period: the rollout
  and its Jacobian in closed form, then the condensed QP (``2N`` variables)
  by the compiled interior-point method of :mod:`wmr_gym.core.qp`. No extra.
* ``"ipopt"``: the full nonlinear program by IPOPT through CasADi (multiple
  shooting, warm start from the shifted plan), the accuracy reference. Needs
  the ``mpc`` extra (``pip install 'wmr-gym[mpc]'``).

A failed solve (the QP or IPOPT does not converge) applies the shifted
previous plan's next input, clipped into the limits, and is counted in
:attr:`NMPCTracker.failures`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wmr_gym.controllers.base import Controller
from wmr_gym.controllers.mpc_model import (
    advance_actuators,
    aware_residuals,
    change_residuals,
    normal_equations,
    reference_inputs,
    residuals,
)
from wmr_gym.core.jit import fresh_jit, tree_cached_jit
from wmr_gym.core.qp import _solve_qp
from wmr_gym.core.validation import check_positives, require
from wmr_gym.robot.actions import ActionMap
from wmr_gym.robot.kinematics import saturation_factor_scalar
from wmr_gym.tasks.tracking.observation import ObservationLayout

__all__ = ["NMPCTracker", "NMPCAwareTracker", "MPC_SOLVERS", "MPC_MODELS",
           "constraint_rows"]

#: The solvers :class:`NMPCTracker` offers.
MPC_SOLVERS = ("rti", "ipopt")
#: Its prediction models: the ideal unicycle, or with the env's delay and velocity loop.
MPC_MODELS = ("nominal", "aware")


@fresh_jit
def work_arrays(n_stage, stage_rows, n_constraints):  # pragma: no cover - compiled
    """The work arrays of :func:`gauss_newton` for ``n_stage`` stages of ``stage_rows``
    residuals each and ``n_constraints`` rows: ``ref, uref, res, jac, hess, grad,
    bound, delta, u`` (zeros)."""
    nu = 2 * n_stage
    return (np.zeros(3 * n_stage), np.zeros(nu), np.zeros(stage_rows * n_stage),
            np.zeros((stage_rows * n_stage, nu)), np.zeros((nu, nu)), np.zeros(nu),
            np.zeros(n_constraints), np.zeros(nu), np.zeros(nu))


@fresh_jit
def gauss_newton(u, steps, ref, uref, sq, dt, index, coef, bound_base, rate_rows, last,
                 model, act, queue, loop, res, jac, hess, grad, bound,
                 delta):  # pragma: no cover - compiled
    """Up to ``steps`` Gauss-Newton steps on the plan ``u`` (in place), each a QP
    over the step under the rows ``index, coef, bound_base`` (:func:`constraint_rows`;
    the first ``rate_rows`` bound the change from ``last``, the input sent last);
    they stop once a step is below 1e-10. ``model``: 0, the nominal model
    (:func:`residuals`); 1, the actuator-aware one (``act``, ``queue``, ``loop`` as
    in :func:`_rti_batch`); 2, the nominal model and the input changes weighed by
    ``sq[5:7]`` (:func:`change_residuals`, in ``res`` after the stages' rows). ``res``
    to ``delta`` are work arrays. Returns False where a QP failed (``u`` then holds
    the steps taken before)."""
    n_rows = 5 * (u.shape[0] // 2)
    depth, n_sub = int(act[0]), int(act[1])
    alpha, dv, dw = act[2], act[3], act[4]
    for _ in range(steps):
        if model == 1:
            aware_residuals(u, queue, depth, loop, n_sub, alpha, dv, dw, dt, ref, uref, sq,
                            res, jac)
        else:
            residuals(u, ref, uref, sq, dt, res[:n_rows], jac[:n_rows])
            if model == 2:
                change_residuals(u, last, sq[5:7], res[n_rows:], jac[n_rows:])
        normal_equations(jac, res, hess, grad)
        for r in range(index.shape[0]):
            bound[r] = bound_base[r] - (coef[r, 0] * u[index[r, 0]]
                                        + coef[r, 1] * u[index[r, 1]])
        for r in range(rate_rows):  # stage 0's rate rows: +-u_0 <= +-u_{-1} + d
            bound[r] += coef[r, 0] * last[r // 2]
        delta[:] = 0.0
        if _solve_qp(hess, grad, index, coef, bound, delta) < 0:
            return False
        size = 0.0
        for j in range(u.shape[0]):
            u[j] += delta[j]
            size = max(size, abs(delta[j]))
        if size <= 1e-10:
            break
    return True


def _rti_batch_plain(obs, n_stage, err_col, ff_col, prev_col, sq, dt, limits, index, coef,
               bound_base, rate_rows, iterations, first_iterations, plans, last, started, out,
               failures, aware, act, queues, loops):  # pragma: no cover - compiled
    """One decision per row of ``obs``: shift the row's plan, take ``iterations``
    Gauss-Newton steps (``first_iterations`` at an episode's first decision, until
    the step is below 1e-10), write the first input to ``out`` and keep the plan.
    With ``aware`` the actuator-aware model predicts: ``act`` holds ``(depth,
    substeps, alpha, dv, dw, rim_speed, track_width)``, ``queues`` and ``loops``
    each row's delay line and velocity-loop estimate."""
    depth, n_sub = int(act[0]), int(act[1])
    alpha, dv, dw = act[2], act[3], act[4]
    nu = 2 * n_stage
    ref, uref, res, jac, hess, grad, bound, delta, u = work_arrays(n_stage, 5, index.shape[0])
    for i in range(obs.shape[0]):
        e = obs[i, err_col:err_col + 3]
        ff = obs[i, ff_col:ff_col + 2]
        for j in range(3 * n_stage):
            ref[j] = obs[i, prev_col + j]
        reference_inputs(e, ff, ref, dt, uref)
        steps = iterations
        if not started[i]:  # a new episode: start from the reference's inputs
            for j in range(nu):
                plans[i, j] = min(limits[j % 2], max(-limits[j % 2], uref[j]))
            last[i, 0], last[i, 1] = plans[i, 0], plans[i, 1]
            started[i] = True
            steps = first_iterations
            # the env starts its loop and delay line at the saturated feedforward
            f = saturation_factor_scalar(ff[0], ff[1], limits[0], limits[1], act[5], act[6])
            loops[i, 0], loops[i, 1] = f * ff[0], f * ff[1]
            for q in range(queues.shape[1]):
                queues[i, q, 0], queues[i, q, 1] = f * ff[0], f * ff[1]
        else:  # the previous plan, one period on
            for j in range(nu - 2):
                plans[i, j] = plans[i, j + 2]
        for j in range(nu):
            u[j] = plans[i, j]
        ok = gauss_newton(u, steps, ref, uref, sq, dt, index, coef, bound_base, rate_rows,
                          last[i], 1 if aware else 0, act, queues[i], loops[i], res, jac,
                          hess, grad, bound, delta)
        if ok:
            for j in range(nu):
                plans[i, j] = u[j]
        else:
            failures[i] += 1
            for j in range(nu):  # the shifted plan, inside the box
                plans[i, j] = min(limits[j % 2], max(-limits[j % 2], plans[i, j]))
        out[i, 0], out[i, 1] = plans[i, 0], plans[i, 1]
        last[i, 0], last[i, 1] = plans[i, 0], plans[i, 1]
        if aware:
            advance_actuators(out[i], queues[i], depth, loops[i], n_sub, alpha, dv, dw)


#: :func:`_rti_batch_plain` compiled into numba's disk cache once, not in every process: its
#: build is named after the text of every module its call tree reads
#: (:func:`~wmr_gym.core.jit.tree_cached_jit`), so an edited helper is compiled anew.
_rti_batch = tree_cached_jit(_rti_batch_plain)


def limit_values(config: Any, values: dict[str, Any]) -> None:
    """Fill the MPC options ``values`` (in place, where not given) from a wmr_gym env's
    ``config``: its period, the robot's wheel-speed diamond where the conditions limit
    the wheels, and the rate limits ``(a_max T, alpha_max T)`` where they limit
    accelerations."""
    robot, cond = config.robot, config.conditions
    values.setdefault("dt", config.dt)
    if cond.wheel_limits:
        values.setdefault("diamond", robot.wheel_diamond)
    if cond.accel_limits:
        values.setdefault("rate", (robot.accel_max * config.dt, robot.alpha_max * config.dt))


def forget_rows(started: NDArray[np.bool_], episode_start: Any) -> NDArray[np.bool_]:
    """Mark the rows whose ``episode_start`` is true (SB3's ``predict`` argument) as
    not started: their next decision plans afresh. Returns those rows' mask (none
    where ``episode_start`` is ``None`` or of another batch size)."""
    starts = np.zeros(started.shape, dtype=bool)
    if episode_start is not None:
        given = np.asarray(episode_start, dtype=bool).reshape(-1)
        if given.shape == started.shape:
            starts = given
            started[starts] = False
    return starts


def constraint_rows(n_stage: int, v_max: float, omega_max: float,
                    diamond: tuple[float, float] | None = None,
                    rate: tuple[float, float] | None = None, stage_periods: int = 1
                    ) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64], int]:
    """The rows ``G u <= h`` of the plan ``u = (v_0, omega_0, ..., v_{N-1}, omega_{N-1})``.

    Parameters
    ----------
    n_stage : int
        ``N``.
    v_max, omega_max : float
        The box [m/s, rad/s].
    diamond : (half_track, rim_speed), optional
        ``|v| + half_track |omega| <= rim_speed`` [m, m/s] (the wheel-speed limit).
    rate : (dv, domega), optional
        ``|v_k - v_{k-1}| <= dv``, ``|omega_k - omega_{k-1}| <= domega`` per period.
    stage_periods : int
        Control periods a stage's input holds: the change between stages may be
        ``stage_periods`` times the rate (stage 0 against ``u_{-1}``: once).

    Returns
    -------
    index, coef, bound : ndarray
        Each row's columns, values and bound. The rate rows come first; those of
        stage 0 have ``u_{-1}`` to be added to their bound (``+u_{-1}`` for the
        upper row, ``-u_{-1}`` for the lower).
    rate_rows : int
        How many rows of stage 0 need ``u_{-1}`` (4, or 0 without rate limits).
    """
    index: list[tuple[int, int]] = []
    coef: list[tuple[float, float]] = []
    bound: list[float] = []

    def add(i0: int, c0: float, i1: int, c1: float, h: float) -> None:
        index.append((i0, i1))
        coef.append((c0, c1))
        bound.append(h)

    rate_rows = 0
    if rate is not None:
        for j in range(2):  # stage 0 against u_{-1}: u_0 <= u_{-1} + d, -u_0 <= -u_{-1} + d
            add(j, 1.0, j, 0.0, rate[j])
            add(j, -1.0, j, 0.0, rate[j])
        rate_rows = 4
        for k in range(1, n_stage):
            for j in range(2):
                add(2 * k + j, 1.0, 2 * (k - 1) + j, -1.0, stage_periods * rate[j])
                add(2 * k + j, -1.0, 2 * (k - 1) + j, 1.0, stage_periods * rate[j])
    for k in range(n_stage):
        for j, limit in ((0, v_max), (1, omega_max)):
            add(2 * k + j, 1.0, 2 * k + j, 0.0, limit)
            add(2 * k + j, -1.0, 2 * k + j, 0.0, limit)
        if diamond is not None:
            half, rim = diamond
            for sv, sw in ((1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)):
                add(2 * k, sv, 2 * k + 1, sw * half, rim)
    return (np.array(index, dtype=np.int64), np.array(coef, dtype=np.float64),
            np.array(bound, dtype=np.float64), rate_rows)


class NMPCTracker(Controller):
    """Nonlinear model predictive tracking of the reference (module docstring).

    Parameters
    ----------
    layout : ObservationLayout
        Must hold ``horizon`` preview poses at stride 1.
    action_map : ActionMap
        The env's actions (absolute mode).
    dt : float
        Control period ``T`` [s].
    horizon : int
        ``N``, control periods predicted (default 20: 1 s at 0.05 s).
    q_p : float
        Position weight [1/m^2].
    q_theta : float
        Heading weight [-] (on ``1 - cos``).
    r_v, r_omega : float
        Input weights [s^2/m^2], [s^2/rad^2] on the deviation from ``u_ref``.
    terminal : float
        Factor on the last stage's pose weights [-].
    diamond : (half_track, rim_speed), optional
        The wheel-speed limit (``d / 2`` [m], ``r phi_max`` [m/s]).
    rate : (dv, domega), optional
        Largest input change per period [m/s, rad/s].
    solver : {"rti", "ipopt"}
        Real-time iteration (compiled) or the full IPOPT solve (CasADi).
    model : {"nominal", "aware"}
        The prediction model: the ideal unicycle driven by the commands
        (``"nominal"``), or with the env's delay line and first-order velocity
        loop, whose parameters it is given (``"aware"``, real-time path only).
    actuators : (delay_steps, lag_tau, substeps, dv, domega), optional
        The aware model's delay [periods], loop time constant [s], substeps per
        period, and the loop's largest change per substep [m/s, rad/s] (``inf``:
        no acceleration limit).
    iterations : int
        Gauss-Newton steps per decision (``"rti"``).
    first_iterations : int
        Gauss-Newton steps at an episode's first decision, which starts from the
        reference's inputs, not from a plan (they stop once a step is below 1e-10).
    preview_stride : int
        The layout's preview stride (must be 1).
    """

    name = "nmpc"
    predictive = True

    def __init__(self, layout: ObservationLayout, action_map: ActionMap, dt: float = 0.05,
                 horizon: int = 20, q_p: float = 100.0, q_theta: float = 1.0,
                 r_v: float = 1.0, r_omega: float = 0.05, terminal: float = 5.0,
                 diamond: tuple[float, float] | None = None,
                 rate: tuple[float, float] | None = None, solver: str = "rti",
                 model: str = "nominal",
                 actuators: tuple[int, float, int, float, float] | None = None,
                 iterations: int = 1, first_iterations: int = 20,
                 preview_stride: int = 1) -> None:
        super().__init__(layout, action_map)
        check_positives("NMPCTracker", dt=dt, q_p=q_p, q_theta=q_theta, r_v=r_v,
                        r_omega=r_omega, terminal=terminal)
        for field, value in (("horizon", horizon), ("iterations", iterations),
                             ("first_iterations", first_iterations)):
            require(isinstance(value, int | np.integer) and not isinstance(value, bool)
                    and 1 <= value <= 200, "NMPCTracker", field,
                    f"must be a whole number in [1, 200], got {value!r}")
        require(solver in MPC_SOLVERS, "NMPCTracker", "solver",
                f"must be one of {MPC_SOLVERS}, got {solver!r}")
        require(model in MPC_MODELS, "NMPCTracker", "model",
                f"must be one of {MPC_MODELS}, got {model!r}")
        require(model == "nominal" or (solver == "rti" and actuators is not None),
                "NMPCTracker", "model", "'aware' needs solver='rti' and the actuators "
                "(delay_steps, lag_tau, substeps, dv, domega)")
        require(layout.preview_steps >= horizon and preview_stride == 1, "NMPCTracker",
                "horizon", f"needs observation.preview_steps >= {horizon} at "
                f"preview_stride 1, got {layout.preview_steps} at {preview_stride}; build the "
                "env with NMPCTracker.policy_env_kwargs()")
        require(action_map.mode == "absolute", "NMPCTracker", "action_mode",
                f"must be 'absolute', got {action_map.mode!r}")
        self.dt, self.horizon = float(dt), int(horizon)
        self.q_p, self.q_theta, self.r_v, self.r_omega = (float(q_p), float(q_theta),
                                                           float(r_v), float(r_omega))
        self.terminal, self.solver, self.iterations = float(terminal), solver, int(iterations)
        self.first_iterations = int(first_iterations)
        self.diamond, self.rate, self.model = diamond, rate, model
        self.actuators = actuators
        depth, tau, n_sub, dv, dw = actuators if actuators is not None else (0, 0.0, 1,
                                                                              math.inf, math.inf)
        alpha = 1.0 - math.exp(-dt / n_sub / tau) if tau > 0 else 1.0
        half, rim = diamond if diamond is not None else (0.5, math.inf)
        self._act = np.array([depth, n_sub, alpha, dv, dw, rim, 2.0 * half], dtype=np.float64)
        self._index, self._coef, self._bound, self._rate_rows = constraint_rows(
            self.horizon, action_map.v_max, action_map.omega_max, diamond, rate)
        self._sq = np.sqrt([self.q_p, 2.0 * self.q_theta, self.r_v, self.r_omega,
                            self.terminal])
        self._limits = np.array([action_map.v_max, action_map.omega_max])
        self._ipopt: Any = None
        self.reset(0)

    @classmethod
    def policy_env_kwargs(cls, horizon: int = 20) -> dict[str, Any]:
        """The env options it needs: ``horizon`` preview poses at stride 1."""
        return {"observation": {"preview_steps": horizon, "preview_stride": 1}}

    @classmethod
    def for_env(cls, env: Any, gains: str | None = None, conditions: str | None = None,
                **values: Any) -> NMPCTracker:
        """Build it for a wmr_gym tracking env: its period, the robot's wheel-speed
        diamond where the env's conditions limit the wheels, and its acceleration
        limits where they limit accelerations (see :meth:`Controller.for_env`).
        With ``model="aware"`` also the conditions' delay, velocity-loop time
        constant and substeps: this variant knows the preset's parameters (the
        loop's acceleration clip is bounded by the rate limits instead of
        predicted)."""
        base = getattr(env, "unwrapped", env)
        config = getattr(base, "config", None)
        if config is None or not hasattr(config, "observation"):
            raise ValueError(f"NMPCTracker.for_env: {type(base).__name__} is no wmr_gym "
                             "tracking env")
        cond = config.conditions
        limit_values(config, values)
        values.setdefault("preview_stride", config.observation.preview_stride)
        if values.get("model", "nominal") == "aware":
            # the loop's acceleration clip is left out of the prediction: where it binds
            # (a large error), the commands' effect has no gradient and the plan stalls;
            # the rate limits below bound the commands instead (docs/baselines.md)
            values.setdefault("actuators", (cond.delay_steps, cond.lag_tau, cond.substeps,
                                            math.inf, math.inf))
        return super().for_env(env, gains, conditions, **values)

    def reset(self, n: int = 0) -> None:
        """Forget the plans (a new batch of ``n`` episodes)."""
        nu = 2 * self.horizon
        self._plans = np.zeros((n, nu))
        self._last = np.zeros((n, 2))
        self._started = np.zeros(n, dtype=np.bool_)
        self.failures = np.zeros(n, dtype=np.int64)
        self._queues = np.zeros((n, max(1, int(self._act[0])), 2))
        self._loops = np.zeros((n, 2))

    @property
    def gains(self) -> dict[str, Any]:
        return {"horizon": self.horizon, "q_p": self.q_p, "q_theta": self.q_theta,
                "r_v": self.r_v, "r_omega": self.r_omega, "terminal": self.terminal,
                "solver": self.solver}

    def predict(self, observation: ArrayLike, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[NDArray[np.float32], None]:
        """SB3-style ``predict``; rows whose ``episode_start`` is true start afresh
        (their plan and last input are forgotten)."""
        forget_rows(self._started, episode_start)
        return super().predict(observation, state, episode_start, deterministic)

    def command(self, observation: ArrayLike) -> NDArray[np.float64]:
        obs = self.observations(observation)
        rows = obs.reshape(-1, obs.shape[-1])
        if rows.shape[0] != self._plans.shape[0]:
            self.reset(rows.shape[0])
        out = np.empty((rows.shape[0], 2))
        if self.solver == "rti":
            _rti_batch(np.ascontiguousarray(rows), self.horizon, self.layout.error.start,
                       self.layout.feedforward.start, self.layout.preview.start, self._sq,
                       self.dt, self._limits, self._index, self._coef, self._bound,
                       self._rate_rows, self.iterations, self.first_iterations,
                       self._plans, self._last,
                       self._started, out, self.failures, self.model == "aware", self._act,
                       self._queues, self._loops)
        else:
            self._ipopt_batch(rows, out)
        return out.reshape(*obs.shape[:-1], 2)

    def _ipopt_batch(self, rows: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        from wmr_gym.controllers.mpc_ipopt import IpoptSolver

        if self._ipopt is None:
            self._ipopt = IpoptSolver(self)
        self._ipopt.decide(rows, out)


class NMPCAwareTracker(NMPCTracker):
    """:class:`NMPCTracker` with the actuator-aware model (``model="aware"``): it
    predicts the env's delay line and velocity loop, whose parameters
    :meth:`for_env` reads from the env's conditions (it knows the preset)."""

    name = "nmpc_aware"

    def __init__(self, layout: ObservationLayout, action_map: ActionMap,
                 **options: Any) -> None:
        options.setdefault("model", "aware")
        super().__init__(layout, action_map, **options)

    @classmethod
    def for_env(cls, env: Any, gains: str | None = None, conditions: str | None = None,
                **values: Any) -> NMPCTracker:
        values.setdefault("model", "aware")
        return super().for_env(env, gains, conditions, **values)
