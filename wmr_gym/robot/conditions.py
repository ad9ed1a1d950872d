"""What makes a simulated robot real: actuation, lag, delay, slip and noise.

Every effect is a field of :class:`Conditions` and is off in the ``"ideal"``
preset. The initial-error distribution is :class:`InitialError`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

from wmr_gym.core.validation import (
    check_integer,
    check_nonnegative,
    coerce,
    normalize_numbers,
    require,
)

__all__ = [
    "Conditions",
    "InitialError",
    "CONDITIONS",
    "DISTURBANCES",
    "INITIAL_ERRORS",
    "get_conditions",
    "get_initial_error",
    "gains_preset",
    "mixture",
    "MAX_DELAY_STEPS",
    "MAX_SUBSTEPS",
]

#: Bounds with a sane use: a delay of 1000 control periods, 1000 substeps a period.
MAX_DELAY_STEPS = 1000
MAX_SUBSTEPS = 1000


@dataclasses.dataclass(frozen=True)
class Conditions:
    """Non-idealities of the robot; the defaults are the ideal unicycle.

    Parameters
    ----------
    wheel_limits
        Saturate commands into the diamond of wheel-speed limits, scaling
        ``v`` and ``omega`` by one factor (curvature kept).
    accel_limits
        Limit the rate of change of the executed ``v``, ``omega`` to the
        robot's ``accel_max``, ``alpha_max``.
    lag_tau
        Time constant of the low-level velocity loop, a first-order lag [s];
        ``0`` executes commands instantly.
    delay_steps
        Input delay, a whole number of control periods.
    slip_v, slip_omega
        Half-width of the per-episode multiplicative error on the executed
        ``v`` and ``omega``: factors are drawn uniformly in ``[1 - s, 1 + s]``
        (wheel slip, wrong wheel radius or track width).
    process_noise_v, process_noise_omega
        Standard deviation of white noise added to the executed ``v`` [m/s]
        and ``omega`` [rad/s], drawn every control period (approximately
        Gaussian, bounded at 3.46 sigma).
    loc_noise_xy, loc_noise_theta
        Standard deviation of the localization error on the measured position
        [m] and heading [rad]; the observation is computed from the measured
        pose (approximately Gaussian, bounded at 3.46 sigma).
    substeps
        Integration substeps per control period for the actuator model (the
        pose is advanced by the exact ZOH step on each substep).
    odometry_scale, odometry_drift
        Wheel-odometry drift (:mod:`wmr_gym.robot.odometry`): with either above 0
        the measured pose is a dead-reckoning estimate whose distances are
        ``1 + epsilon`` times the true ones and whose heading bias grows as ``r t``;
        ``epsilon`` [-] and ``r`` [rad/s] are drawn per episode with these standard
        deviations (approximately Gaussian, bounded at 3.46 sigma). The white
        localization noise comes on top. Off (0) in every preset.
    """

    wheel_limits: bool = False
    accel_limits: bool = False
    lag_tau: float = 0.0
    delay_steps: int = 0
    slip_v: float = 0.0
    slip_omega: float = 0.0
    process_noise_v: float = 0.0
    process_noise_omega: float = 0.0
    loc_noise_xy: float = 0.0
    loc_noise_theta: float = 0.0
    substeps: int = 1
    odometry_scale: float = 0.0
    odometry_drift: float = 0.0

    @property
    def disturbed(self) -> bool:
        """Whether the robot departs from the nominal unicycle in a way no limit
        predicts: a lag, a delay, slip, process or localization noise, odometry
        drift (:data:`DISTURBANCES`)."""
        return any(getattr(self, field) for field in DISTURBANCES)

    def __post_init__(self) -> None:
        for field in ("wheel_limits", "accel_limits"):
            require(isinstance(getattr(self, field), bool), "Conditions", field,
                    f"must be True or False, got {getattr(self, field)!r}")
        for field, high in (("lag_tau", 60.0), ("process_noise_v", 100.0),
                            ("process_noise_omega", 100.0), ("loc_noise_xy", 100.0),
                            ("loc_noise_theta", math.pi), ("slip_v", 1.0), ("slip_omega", 1.0),
                            ("odometry_scale", 0.2), ("odometry_drift", 0.1)):
            check_nonnegative("Conditions", field, getattr(self, field), high)
        for field in ("slip_v", "slip_omega"):
            require(getattr(self, field) < 1.0, "Conditions", field,
                    f"must be < 1 (a factor 1 - s must stay positive), got {getattr(self, field)}")
        for field, low, high in (("delay_steps", 0, MAX_DELAY_STEPS),
                                 ("substeps", 1, MAX_SUBSTEPS)):
            check_integer("Conditions", field, getattr(self, field), low, high)
        normalize_numbers(self, ("lag_tau", "slip_v", "slip_omega", "process_noise_v",
                                 "process_noise_omega", "loc_noise_xy", "loc_noise_theta",
                                 "odometry_scale", "odometry_drift"),
                          ("delay_steps", "substeps"))


#: The fields of :class:`Conditions` that disturb the nominal unicycle (the limits and
#: the substeps do not: a model predicts them).
DISTURBANCES = ("lag_tau", "delay_steps", "slip_v", "slip_omega", "process_noise_v",
                "process_noise_omega", "loc_noise_xy", "loc_noise_theta", "odometry_scale",
                "odometry_drift")

#: Named presets. ``"realistic"`` is the environment's default.
CONDITIONS: Mapping[str, Conditions] = {
    "ideal": Conditions(),
    "realistic": Conditions(
        wheel_limits=True,
        accel_limits=True,
        lag_tau=0.05,
        delay_steps=1,
        slip_v=0.05,
        slip_omega=0.10,
        process_noise_v=0.01,
        process_noise_omega=0.02,
        loc_noise_xy=0.01,
        loc_noise_theta=0.01,
        substeps=2,
    ),
    "harsh": Conditions(
        wheel_limits=True,
        accel_limits=True,
        lag_tau=0.2,
        delay_steps=3,
        slip_v=0.15,
        slip_omega=0.30,
        process_noise_v=0.05,
        process_noise_omega=0.10,
        loc_noise_xy=0.03,
        loc_noise_theta=0.03,
        substeps=4,
    ),
}


@dataclasses.dataclass(frozen=True)
class InitialError:
    """Distribution of the start pose around the reference's start pose.

    The position offset has a uniformly random direction and a length drawn
    uniformly in ``[position_min, position_max]`` [m]; the heading offset is
    uniform in ``[-heading_max, heading_max]`` [rad].
    """

    position_min: float = 0.0
    position_max: float = 0.2
    heading_max: float = 0.2

    def __post_init__(self) -> None:
        for field, high in (("position_min", 1e3), ("position_max", 1e3),
                            ("heading_max", math.pi)):
            check_nonnegative("InitialError", field, getattr(self, field), high)
        normalize_numbers(self, ("position_min", "position_max", "heading_max"))
        require(self.position_min <= self.position_max, "InitialError", "position_min",
                f"must be <= position_max ({self.position_max}), got {self.position_min}")
        require(self.heading_max <= math.pi, "InitialError", "heading_max",
                f"must be <= pi, got {self.heading_max}")


#: Named initial-error presets; the environment's default is ``"small"``.
INITIAL_ERRORS: Mapping[str, InitialError] = {
    "none": InitialError(0.0, 0.0, 0.0),
    "small": InitialError(0.0, 0.2, 0.2),
    "large": InitialError(0.5, 2.0, 3.0),
    # between small and large, apart from both: the held-out set's (no agent trains or
    # is selected on it, no gain is tuned on it)
    "medium": InitialError(0.2, 0.5, 0.6),
}


def mixture(conditions: Any) -> list[Any]:
    """The entries of a training mixture: a list or tuple of presets or configs as a
    list, any single one as a list of one."""
    return list(conditions) if isinstance(conditions, (list, tuple)) else [conditions]


def gains_preset(value: Any) -> str:
    """The preset whose tuned gains a law uses under ``value`` (a preset name, a
    :class:`Conditions` or anything else a scenario may hold): the preset it names or
    equals, ``"realistic"`` for conditions of their own (the robustness sweeps')."""
    if isinstance(value, str) and value in CONDITIONS:
        return value
    if isinstance(value, Conditions):
        for name, preset in CONDITIONS.items():
            if value == preset:
                return name
    return "realistic"


def get_conditions(value: str | Mapping[str, Any] | Conditions) -> Conditions:
    """Resolve a preset name, a mapping (may hold ``"preset"``) or an instance."""
    return coerce(Conditions, value, CONDITIONS, "conditions")


def get_initial_error(value: str | Mapping[str, Any] | InitialError) -> InitialError:
    """Resolve a preset name, a mapping (may hold ``"preset"``) or an instance."""
    return coerce(InitialError, value, INITIAL_ERRORS, "initial_error")
