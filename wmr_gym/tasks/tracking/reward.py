"""The tracking reward: dense, bounded in [0, 1], never favouring an early end.

``r = exp(-||e_p|| / sigma_p) * (1 - w_h + w_h (1 + cos e3) / 2)
     * (1 - w_e effort - w_s smoothness)``

* ``tracking = exp(-||e_p|| / sigma_p)`` uses the *true* position error
  ``||(e1, e2)||`` [m]; it has a gradient at any distance.
* ``heading = (1 + cos e3) / 2`` only counts through the tracking factor, so
  turning in place far from the reference earns nothing.
* ``effort`` is the squared deviation of the applied command from the
  feedforward, normalized by the limits and clipped to [0, 1];
  ``smoothness`` the squared change of the applied command between periods,
  normalized likewise, over ``s_s^2`` and clipped to [0, 1]: ``s_s``
  (``smoothness_scale``, default 2, the largest change a box action can ask for)
  is the normalized change whose penalty is full.

Every step earns ``r >= 0``, so ending an episode early (getting lost) can only
lose reward.
"""

from __future__ import annotations

import dataclasses
import math

from wmr_gym.core.jit import jit
from wmr_gym.core.validation import check_positive, is_real, normalize_numbers, require

__all__ = ["RewardConfig", "reward_scalar", "REWARD_TERMS"]

#: Names of the reward terms reported in ``info["reward_terms"]``.
REWARD_TERMS = ("tracking", "heading", "effort", "smoothness")


@dataclasses.dataclass(frozen=True)
class RewardConfig:
    """Weights of the reward (dimensionless) and its length scale.

    Parameters
    ----------
    position_scale
        ``sigma_p`` [m]: distance at which the tracking factor is ``1/e``.
    heading_weight
        ``w_h`` in [0, 1]: share of the reward that needs the heading right.
    effort_weight, smoothness_weight
        ``w_e``, ``w_s`` >= 0 with ``w_e + w_s <= 1``.
    smoothness_scale
        ``s_s`` > 0 [-]: the norm of the normalized command change
        ``(dv / v_max, domega / omega_max)`` per period whose smoothness penalty
        is full; below it the penalty is ``(change / s_s)^2``. A smaller one makes
        small changes cost more.
    """

    position_scale: float = 0.5
    heading_weight: float = 0.3
    effort_weight: float = 0.05
    smoothness_weight: float = 0.05
    smoothness_scale: float = 2.0

    def __post_init__(self) -> None:
        check_positive("RewardConfig", "position_scale", self.position_scale)
        check_positive("RewardConfig", "smoothness_scale", self.smoothness_scale)
        for field in ("heading_weight", "effort_weight", "smoothness_weight"):
            value = getattr(self, field)
            require(is_real(value) and 0 <= value <= 1, "RewardConfig", field,
                    f"must be in [0, 1], got {value!r}")
        require(self.effort_weight + self.smoothness_weight <= 1, "RewardConfig",
                "effort_weight", "effort_weight + smoothness_weight must be <= 1")
        normalize_numbers(self, ("position_scale", "heading_weight", "effort_weight",
                                 "smoothness_weight", "smoothness_scale"))


@jit
def reward_scalar(e1: float, e2: float, cos_e3: float, dv: float, dw: float, sv: float,
                  sw: float, position_scale: float, heading_weight: float,
                  effort_weight: float, smoothness_weight: float, smoothness_gain: float
                  ) -> tuple[float, float, float, float, float]:
    """Reward and its terms for one step.

    Parameters
    ----------
    e1, e2
        True position error [m] in the robot frame.
    cos_e3
        Cosine of the true heading error ``e3`` (the kernel has it as the dot
        product of the robot's and the reference's heading vectors).
    dv, dw
        Applied command minus feedforward, divided by ``v_max``, ``omega_max``.
    sv, sw
        Change of the applied command since the last period, divided likewise.
    smoothness_gain
        ``1 / s_s^2`` (:attr:`RewardConfig.smoothness_scale`).

    Returns
    -------
    reward, tracking, heading, effort, smoothness
    """
    # the reciprocal does not wait for the error: off the kernel's critical path
    tracking = math.exp(-math.sqrt(e1 * e1 + e2 * e2) * (1.0 / position_scale))
    heading = 0.5 * (1.0 + cos_e3)
    effort = min(1.0, dv * dv + dw * dw)
    smooth = min(1.0, smoothness_gain * (sv * sv + sw * sw))
    r = tracking * (1.0 - heading_weight + heading_weight * heading)
    r *= 1.0 - effort_weight * effort - smoothness_weight * smooth
    return r, tracking, heading, effort, smooth
