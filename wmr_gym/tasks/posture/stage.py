"""The posture task's stage of the shared step kernel, and its polar coordinates.

The robot, its actuators and the integration are the tracking task's
(:mod:`wmr_gym.sim.kernel`); the goal is the reference, held still (``v_d =
omega_d = 0``), so the goal error ``(e1, e2, e3)`` in the robot frame is the
tracking error against it. This module adds what differs:

* the observation: ``e``, the polar coordinates ``(rho, gamma, delta)`` and
  their cosines and sines (:data:`~wmr_gym.tasks.posture.observation.COLUMNS`);
* the reward, from the *true* error: the change of the potential
  ``Phi = -(rho / progress_scale + heading_weight |e3| + precision_weight
  (ln(1 + rho / tol_xy) + ln(1 + |e3| / tol_theta)))`` (a potential
  difference: going back and forth, or spinning round, earns nothing), minus
  a cost per period and the effort and smoothness penalties, plus a bonus on
  success;
* success: ``rho <= tolerance`` and ``|e3| <= tolerance`` held for the dwell
  (the episode terminates with ``info["is_success"] = True``); lost:
  ``rho > max_distance`` (terminates); the time limit truncates.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wmr_gym.core.jit import borrowing_jit, jit
from wmr_gym.robot.kinematics import wrap_angle, wrap_angle_scalar
from wmr_gym.sim.kernel import TaskStage, measure, observe_error
from wmr_gym.sim.state import O, P, S, TaskSpec

__all__ = ["POSTURE", "POSTURE_STAGE", "POSTURE_TERMS", "polar_coordinates",
           "polar_coordinates_scalar"]

#: Names of the posture reward terms (``info["reward_terms"]``): the potential's
#: change, the period's cost, effort, smoothness and success (0 or 1).
POSTURE_TERMS = ("progress", "time", "effort", "smoothness", "success")

#: The posture-regulation task.
#: The kernel parameters that only this stage reads.
POSTURE_PARAMS = ("goal_tolerance_xy", "goal_tolerance_theta", "dwell_steps", "time_cost",
                  "success_bonus", "precision_weight", "obs_near", "obs_polar", "obs_trig",
                  "max_distance", "progress_scale", "goal_heading_weight",
                  "goal_effort_weight", "goal_smooth_weight")

POSTURE = TaskSpec("posture", POSTURE_TERMS, POSTURE_PARAMS)


@jit
def polar_coordinates_scalar(e1: float, e2: float, e3: float) -> tuple[float, float, float]:
    """``(rho, gamma, delta)`` of a goal error: ``rho = hypot(e1, e2)`` [m],
    ``gamma = atan2(e2, e1)`` [rad] (0 at ``rho = 0``), ``delta = wrap(gamma - e3)``."""
    return math.hypot(e1, e2), math.atan2(e2, e1), wrap_angle_scalar(math.atan2(e2, e1) - e3)


def polar_coordinates(error: ArrayLike) -> NDArray[np.float64]:
    """Polar coordinates ``(..., 3)`` = ``(rho, gamma, delta)`` of goal errors
    ``(..., 3)`` = ``(e1, e2, e3)`` (docs/math.md, posture regulation)."""
    e = np.asarray(error, dtype=np.float64)
    gamma = np.arctan2(e[..., 1], e[..., 0])
    return np.stack([np.hypot(e[..., 0], e[..., 1]), gamma, wrap_angle(gamma - e[..., 2])],
                    axis=-1)


@borrowing_jit(inline="always")
def _potential(e1, e2, e3, par):
    """``Phi = -(rho / progress_scale + heading_weight |e3| + precision_weight
    (ln(1 + rho / tol_xy) + ln(1 + |e3| / tol_theta)))`` of a true error: linear far
    from the goal, steep within a few tolerances of it."""
    rho, turn = math.hypot(e1, e2), abs(e3)
    near = math.log1p(rho / par[P.goal_tolerance_xy]) + math.log1p(
        turn / par[P.goal_tolerance_theta])
    return -(rho / par[P.progress_scale] + par[P.goal_heading_weight] * turn
             + par[P.precision_weight] * near)


@borrowing_jit(inline="always")
def _observe(i, k, c, s, st, ref, r, par, out):
    """The posture observation of row ``i`` at step ``k``; returns ``cos e3`` (true)."""
    cos_e3, m1, m2, m3, mx, my, mth, mc, ms = measure(i, k, c, s, st, ref, r, par, out)
    rho, gamma, delta = polar_coordinates_scalar(m1, m2, m3)
    obs = out[O.obs]
    observe_error(obs, i, par, m1, m2, m3)
    bound = par[P.error_bound]
    col = int(par[P.obs_polar])
    obs[i, col], obs[i, col + 1], obs[i, col + 2] = min(bound, rho), gamma, delta
    col = int(par[P.obs_trig])
    obs[i, col], obs[i, col + 1] = math.cos(gamma), math.sin(gamma)
    obs[i, col + 2], obs[i, col + 3] = math.cos(delta), math.sin(delta)
    obs[i, col + 4], obs[i, col + 5] = math.cos(m3), math.sin(m3)
    col = int(par[P.obs_near])
    if col >= 0:  # the distance and heading error on a log scale of the tolerance
        obs[i, col] = math.log1p(min(bound, rho) / par[P.goal_tolerance_xy])
        obs[i, col + 1] = math.copysign(math.log1p(abs(m3) / par[P.goal_tolerance_theta]), m3)
    return cos_e3


@borrowing_jit(inline="always")
def _outcome(i, k, v, w, vd, wd, cos_e3, n_steps, st, par, out):
    """Posture reward, terms, success and episode end of row ``i`` after step ``k``."""
    e1, e2, e3 = out[O.error][i, 0], out[O.error][i, 1], out[O.error][i, 2]
    vmax, wmax = par[P.v_max], par[P.omega_max]
    prev_cmd, terms = st[S.prev_cmd], out[O.terms]
    phi = _potential(e1, e2, e3, par)
    progress = phi - st[S.potential][i]
    st[S.potential][i] = phi
    sv, sw = (v - prev_cmd[i, 0]) / vmax, (w - prev_cmd[i, 1]) / wmax
    effort = min(1.0, (v / vmax) ** 2 + (w / wmax) ** 2)
    smooth = min(1.0, 0.25 * (sv * sv + sw * sw))
    rho = math.hypot(e1, e2)
    if rho <= par[P.goal_tolerance_xy] and abs(e3) <= par[P.goal_tolerance_theta]:
        st[S.held][i] += 1
    else:
        st[S.held][i] = 0
    success = st[S.held][i] >= int(par[P.dwell_steps])
    lost = rho > par[P.max_distance]
    rw = progress - par[P.time_cost] - par[P.goal_effort_weight] * effort \
        - par[P.goal_smooth_weight] * smooth
    if success:
        rw += par[P.success_bonus]
    out[O.reward][i] = rw
    terms[0, i], terms[1, i], terms[2, i] = progress, par[P.time_cost], effort
    terms[3, i], terms[4, i] = smooth, 1.0 if success else 0.0
    out[O.success][i] = success
    out[O.terminated][i] = success or lost
    out[O.truncated][i] = not (success or lost) and k >= n_steps


@borrowing_jit(inline="always")
def _start(i, st, ref, r, par, out):  # pragma: no cover - compiled
    """The task's state at a reset: no period held yet, and the potential of the start
    pose (the first step's progress is measured from it)."""
    st[S.held][i] = 0
    st[S.potential][i] = _potential(out[O.error][i, 0], out[O.error][i, 1], out[O.error][i, 2],
                                    par)


#: The posture task's stage of the step kernel.
POSTURE_STAGE = TaskStage(_observe, _outcome, _start)
