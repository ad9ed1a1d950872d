"""Wheel-odometry drift: the pose estimate of encoder dead reckoning.

Real encoder odometry integrates the wheels' motion, so its errors grow with the
path instead of staying white: a wrong wheel radius scales every distance, and a
heading that drifts (a gyro's bias, unequal wheel radii) turns every later step.
With the effect on (:class:`~wmr_gym.robot.conditions.Conditions`'
``odometry_scale`` and ``odometry_drift``), the pose the observation is computed
from is this estimate (plus the white localization noise), not the true pose.

Model (docs/math.md §7). The estimate starts at the true pose at a reset. Each
control period it adds the true motion of the period, measured in the robot's
body frame, with two per-episode errors:

* the scale error ``epsilon``: the estimated distance is ``(1 + epsilon)`` times
  the true one;
* the heading-bias rate ``r`` [rad/s]: the estimated heading turns by ``r dt``
  more than the true one, so the bias grows as ``r t``.

Both are drawn per episode (approximately Gaussian, bounded at 3.46 sigma, from the
episode's noise key: no generator is called, and an episode with the effect off
draws the same numbers as before it existed). Closed forms: with ``r = 0`` the
estimate is ``p0 + (1 + epsilon) (p - p0)`` with the true heading; turning in place,
its heading is ``theta + r t``.
"""

from __future__ import annotations

import numpy as np

from wmr_gym.core.jit import jit
from wmr_gym.core.trig import sinc_cos_scalar
from wmr_gym.robot.noise import normal_scalar

__all__ = ["ODOMETRY_KEY_TAG", "odometry_errors_scalar", "odometry_step_scalar"]

#: XOR-ed into an episode's noise key for its odometry draws: a key space of its own
#: (episode keys are below 2^53), so the per-step noise stays as it is.
ODOMETRY_KEY_TAG = np.uint64(0xD1B54A32D192ED03)


@jit(inline="always")
def odometry_errors_scalar(key: np.uint64, scale_sd: float, drift_sd: float
                           ) -> tuple[float, float]:
    """An episode's odometry errors: the scale error ``epsilon`` (standard deviation
    ``scale_sd``) and the heading-bias rate ``r`` [rad/s] (``drift_sd``)."""
    tagged = key ^ ODOMETRY_KEY_TAG
    return scale_sd * normal_scalar(tagged, 0, 0), drift_sd * normal_scalar(tagged, 0, 1)


@jit(inline="always")
def odometry_step_scalar(x_hat: float, y_hat: float, th_hat: float, c_hat: float,
                         s_hat: float, x0: float, y0: float, th0: float, c0: float, s0: float,
                         x1: float, y1: float, th1: float, epsilon: float, bias_turn: float
                         ) -> tuple[float, float, float, float, float]:
    """The estimate ``(x_hat, y_hat, th_hat, cos th_hat, sin th_hat)`` after the robot
    moved from ``(x0, y0, th0)`` (heading ``(c0, s0)``) to ``(x1, y1, th1)`` [m, m, rad],
    with the scale error ``epsilon`` and ``bias_turn = r dt`` [rad]."""
    dx, dy = x1 - x0, y1 - y0
    forward = c0 * dx + s0 * dy  # the period's motion in the body frame it started in
    left = c0 * dy - s0 * dx
    scale = 1.0 + epsilon
    x_hat += scale * (c_hat * forward - s_hat * left)
    y_hat += scale * (s_hat * forward + c_hat * left)
    turn = (th1 - th0) + bias_turn
    sinc, ct = sinc_cos_scalar(turn)
    sn = turn * sinc
    return x_hat, y_hat, th_hat + turn, c_hat * ct - s_hat * sn, s_hat * ct + c_hat * sn
